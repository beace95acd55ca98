"""``python -m sweep gait=trot grid=omega [key=value ...]``: run a grid of trials (docs/guide/sweeps.md)."""

import sys

from sweep.cli import main, precheck, resume_argv

if __name__ == "__main__":
    precheck(sys.argv[1:])
    sys.argv = [sys.argv[0], *resume_argv(sys.argv[1:])]
    main()
