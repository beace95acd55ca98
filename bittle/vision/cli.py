"""``python -m bittle marker -o FILE [--mm N]`` and ``python -m bittle track VIDEO --marker-mm N [-o CSV]
[--plot PNG] [--camera YAML] [--sync RECORD]``: the subcommands of :mod:`bittle.cli` that measure a walk on video.

Exit status: 0 done, 1 a file that cannot be written, 2 bad input (one line, nothing written).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .marker import DEFAULT_MM, DICTIONARY, MARKER_ID, MarkerError, check_size, write_marker
from .sync import SyncError, line_up, record_walk
from .track import CAMERA_KEYS, TrackError, detect_video, plot_track, read_camera, summarize, track_of, write_track_csv

COMMANDS = ("marker", "track")
EXIT_OK, EXIT_FAULT, EXIT_USAGE = 0, 1, 2


def add_parsers(sub) -> None:
    m = sub.add_parser("marker", help="write a printable ArUco marker for the robot's back (PDF or PNG, true size)")
    m.add_argument("-o", "--output", type=Path, required=True, metavar="FILE", help="the page: FILE.pdf or FILE.png")
    m.add_argument(
        "--mm", type=float, default=DEFAULT_MM, help=f"side of the black square, mm (default {DEFAULT_MM:g})"
    )
    t = sub.add_parser("track", help="follow the marker through a video filmed from above: path, speed, heading")
    t.add_argument("video", type=Path, help="the video (any format OpenCV's ffmpeg reads: MP4, MOV...)")
    t.add_argument(
        "--marker-mm", type=float, required=True, metavar="N", help="the printed marker's side, mm, as measured"
    )
    t.add_argument("-o", "--output", type=Path, metavar="FILE", help="write the path as CSV (t_s, x_m, y_m, ...)")
    t.add_argument("--plot", type=Path, metavar="FILE", help="draw the path and heading to FILE (PNG, PDF, SVG)")
    t.add_argument(
        "--camera",
        type=Path,
        metavar="FILE",
        help=f"camera intrinsics (OpenCV YAML: {', '.join(CAMERA_KEYS)}); default: the marker's side as the scale",
    )
    t.add_argument(
        "--sync", type=Path, metavar="RECORD", help="a replay's record: write t_s in its clock, by the start of motion"
    )


def _err(message: str) -> None:
    sys.stderr.write(f"bittle: {' '.join(str(message).split())}\n")
    sys.stderr.flush()


def _writable(path: Path | None, option: str) -> None:
    if path is not None and (path.is_dir() or not path.parent.is_dir()):
        why = "is a directory" if path.is_dir() else f"folder {path.parent} does not exist"
        raise TrackError(f"{option} {path}: {why}")


def body_length_m() -> float:
    """m, the Bittle's body length as the sweep measures it (conf/robot/bittle.yaml's body_length, on its URDF)."""
    from sweep.config.compose import compose_config
    from sweep.trial.spec import trial_spec
    from sweep.trial.world import measure_body

    from ..config_file import BITTLE_OVERRIDES

    spec = trial_spec(compose_config(list(BITTLE_OVERRIDES)))
    return measure_body(spec.robot, spec.sim)


def marker(args: argparse.Namespace) -> int:
    try:
        mm = check_size(args.mm)
        if args.output.suffix.lower() not in (".pdf", ".png"):
            raise MarkerError(f"the marker file must end in .pdf or .png, got {args.output.name!r}")
        _writable(args.output, "-o")
    except (MarkerError, TrackError) as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    try:
        write_marker(args.output, mm)
    except OSError as exc:
        _err(f"error: cannot write {args.output}: {exc.strerror or exc}")
        return EXIT_FAULT
    print(f"wrote {args.output}: ArUco {DICTIONARY} id {MARKER_ID}, {mm:g} mm (A4, print at actual size)")
    return EXIT_OK


def _read_record(path: Path):
    """The record at ``path`` (:func:`bittle.record.read_record`), imported only for ``--sync``."""
    from ..record import read_record

    return read_record(path)


def _record_error() -> type[Exception]:
    from ..record import RecordError

    return RecordError


def track(args: argparse.Namespace) -> int:
    refusals: tuple[type[Exception], ...] = (TrackError, SyncError)
    if args.sync is not None:
        refusals += (_record_error(),)
    try:
        if not (math.isfinite(args.marker_mm) and args.marker_mm > 0):
            raise TrackError(f"--marker-mm must be > 0 (the marker's black square, mm), got {args.marker_mm:g}")
        _writable(args.output, "-o")
        _writable(args.plot, "--plot")
        camera = read_camera(args.camera) if args.camera is not None else None
        record = _read_record(args.sync) if args.sync is not None else None
        path = track_of(detect_video(args.video), args.marker_mm / 1000.0, camera)
        summary = summarize(path, body_length_m())
        sync = None
        if record is not None:
            span = None if summary.start_s is None else (summary.start_s, summary.end_s)
            sync = line_up(span, record_walk(record))
    except refusals as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    scale = "camera file" if camera is not None else f"marker's side: {path.scale_px_per_m:.0f} px/m"
    print(f"tracked {args.video} ({scale}); times in the video's clock")
    for line in summary.lines():
        print(line)
    if sync is not None:
        path = path.shifted(sync.offset_s)
        print(sync.line(str(args.sync)))
    try:
        if args.output is not None:
            write_track_csv(path, args.output)
            print(f"wrote {args.output}" + (" (t_s in the record's clock)" if sync is not None else ""))
        if args.plot is not None:
            plot_track(path, summary if sync is None else summary.shifted(sync.offset_s), args.plot)
            print(f"wrote {args.plot}")
    except OSError as exc:
        _err(f"error: cannot write: {exc.strerror or exc}")
        return EXIT_FAULT
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    return marker(args) if args.command == "marker" else track(args)
