"""``python -m bittle.virtual``: a virtual Bittle on a pseudo-terminal (see :mod:`bittle.virtual.cli`).

PyBullet prints on the process's C-level stdout (its build time when it loads, whenever its buffer is flushed); the
port's path must be the first line a caller reads. So file descriptor 1 goes to /dev/null for C code, and Python's
``sys.stdout`` writes, line-buffered, to a copy of the real stdout.
"""

import os
import sys


def _stdout_for_python_only() -> None:
    sys.stdout.flush()
    real = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.close(null)
    sys.stdout = os.fdopen(real, "w", buffering=1)


if __name__ == "__main__":
    _stdout_for_python_only()
    from bittle.virtual.cli import main

    raise SystemExit(main())
