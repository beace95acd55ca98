"""``python -m sweep gait=trot grid=omega [key=value ...]``: run a grid of trials (docs/guide/sweeps.md)."""

import sys

from sweep.run.warm import start_early

if __name__ == "__main__":
    start_early(sys.argv[1:])  # an n_jobs=1 run's worker imports the engine while this process composes the run
    from sweep.calibration import expand_calibration
    from sweep.cli import exit_now, main, precheck, resume_argv
    from sweep.config.errors import ConfigError
    from sweep.run.runner import stop_workers

    try:
        try:  # robot.calibration=<file>: its fitted keys, before anything checks or composes the command line
            sys.argv = [sys.argv[0], *expand_calibration(sys.argv[1:])]
        except ConfigError as exc:
            sys.stderr.write(f"error: {exc}\n")
            raise SystemExit(2) from None
        precheck(sys.argv[1:])
        sys.argv = [sys.argv[0], *resume_argv(sys.argv[1:])]
        main()
        status = 0
    except SystemExit as exc:
        status = exc.code
    finally:
        stop_workers()  # a refused run's early worker exits now, not once its imports are done
    exit_now(status)
