"""The ``calibrate`` subcommand of :mod:`bittle.cli`: ``python -m bittle calibrate RECORD [RECORD ...] [--track FILE]
[-o FILE]`` fits the model's servo and feet to replay records (:mod:`bittle.calibrate`).

Exit status: 0 done, 1 a file that cannot be written, 2 bad input (one line, nothing written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

COMMAND = "calibrate"
EXIT_OK, EXIT_FAULT, EXIT_USAGE = 0, 1, 2


def _err(message: str) -> None:
    sys.stderr.write(f"bittle: {' '.join(message.split())}\n")
    sys.stderr.flush()


def add_parser(sub) -> None:
    c = sub.add_parser(COMMAND, help="fit the model's servo and feet to replay records (their IMU and speed)")
    c.add_argument("records", nargs="+", type=Path, metavar="RECORD", help="replay records (<run>/replays/<time>)")
    c.add_argument("--track", type=Path, metavar="FILE", help="the walk's track CSV (bittle track -o), for the speed")
    c.add_argument("-o", "--output", type=Path, metavar="FILE", help="write the calibration here (default: print it)")
    c.add_argument("--trials", type=int, default=120, metavar="N", help="models tried: scans, CMA-ES (default 120)")
    c.add_argument("--jobs", type=int, default=-1, metavar="N", help="simulations run at once (default -1: one a core)")
    c.add_argument("--seed", type=int, default=0, metavar="N", help="the search's seed (default 0)")


def run(args: argparse.Namespace) -> int:
    """``calibrate``: the model fitted to the records, written to ``-o`` (bittle/calibrate.py)."""
    from . import calibrate as cal  # numpy, Optuna and the simulation: only for this command
    from . import calibration_file as cal_file
    from . import observation as obs

    if args.trials < 1:
        _err(f"error: --trials must be >= 1, got {args.trials}")
        return EXIT_USAGE
    if args.jobs == 0:
        _err("error: --jobs must be a number of processes (or -1, one a core), got 0")
        return EXIT_USAGE
    if args.track is not None and len(args.records) != 1:
        _err("error: --track is the track of one walk: give it with one record")
        return EXIT_USAGE
    if args.output is not None and (why := _unwritable(args.output)):
        _err(f"error: -o {why}")
        return EXIT_USAGE
    try:
        track = obs.read_track(args.track) if args.track is not None else None
        observed = [obs.observe(r, track, args.track) for r in args.records]
        board, firmware = obs.check_same_board(observed)
    except obs.CalibrationError as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    for o in observed:
        f = o.features
        speed = "no speed (no walked_m, no track)" if f.speed_m_s is None else f"speed {f.speed_m_s:.3f} m/s"
        print(
            f"{o.record.path}: {o.record.delivery} {o.record.gait}, {o.gait_s:.1f} s of gait, "
            f"{len(o.record.imu)} IMU samples; gait line {f.freq_hz:.2f} Hz, pitch {abs(f.pitch):.2f} deg, "
            f"roll {abs(f.roll):.2f} deg; {speed}"
        )
    print(
        f"fitting {len(cal.PARAMETERS)} parameters to {len(observed)} record(s) of a {board} ({firmware}), "
        f"{args.trials} trials (scans, then CMA-ES)"
    )
    result = cal.fit(observed, trials=args.trials, seed=args.seed, progress=print, n_jobs=args.jobs)
    data = cal_file.calibration_data(result, observed)
    for line in cal_file.describe(data):
        print(line)
    print(f"took {result.wall_s:.0f} s")
    if args.output is None:
        sys.stdout.write(yaml.safe_dump(data, sort_keys=False))
        return EXIT_OK
    try:
        cal_file.write_calibration(data, args.output)
        traces = cal_file.write_traces(observed, result.values, args.output)
    except OSError as exc:
        _err(f"error: cannot write {args.output}: {exc.strerror or exc}")
        return EXIT_FAULT
    print(f"wrote {traces}: the robot's IMU beside the calibrated model's, per record")
    print(f"wrote {args.output}; sweep with it: python -m sweep robot=bittle robot.calibration={args.output}")
    return EXIT_OK


def _unwritable(path: Path) -> str | None:
    if path.is_dir():
        return f"{path} is a directory"
    if not path.parent.is_dir():
        return f"{path}: folder {path.parent} does not exist"
    return None
