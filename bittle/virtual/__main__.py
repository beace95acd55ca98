"""``python -m bittle.virtual``: a virtual Bittle on a pseudo-terminal (see :mod:`bittle.virtual.cli`).

PyBullet prints on the process's C-level stdout (its build time when it loads, whenever its buffer is flushed); the
port's path must be the first line a caller reads. So file descriptor 1 goes to /dev/null for C code, and Python's
``sys.stdout`` writes, line-buffered, to a copy of the real stdout.
"""

import os
import sys

sys.stdout.flush()
_real = os.dup(1)
_null = os.open(os.devnull, os.O_WRONLY)
os.dup2(_null, 1)
os.close(_null)
sys.stdout = os.fdopen(_real, "w", buffering=1)

from .cli import main  # noqa: E402

raise SystemExit(main())
