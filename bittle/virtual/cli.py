"""Command line of ``python -m bittle.virtual``: a virtual Bittle on a pseudo-terminal until Ctrl-C (or SIGTERM).

It prints the port's path on its first line, then what it is; a client opens that path as it would a Bittle's USB
port (``--link PATH``: also at PATH, a symbolic link made once the port is open). At exit (Ctrl-C, SIGTERM, SIGHUP,
``--exit-after``) the link is removed, the port closed, the report written (``--report``) and the GIF of what the
robot did drawn and written (``--gif``).
Exit status: 0 stopped, 1 a fault (the pty, the report file, the GIF), 2 a bad command line (nothing opened).
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path

from opencat.boards import BAUD
from opencat.versions import BIBOARD_GB_SINCE
from sweep.config.errors import ConfigError
from sweep.trial.spec import TrialSpec

from .app import (
    DEFAULT_BOOT_S,
    DEFAULT_MODELS,
    DEFAULT_VERSIONS,
    GIF_KEEP_S,
    GIF_SIZE,
    VIDEO_FPS,
    VIDEO_MARKER_MM,
    VIDEO_SIZE,
    Options,
    VirtualBittle,
    robot_spec,
    write_report,
)
from .port import PortError, link_refusal, make_link, remove_link
from .rules import REPORT_TOKEN, Faults, Identity

PROG = "bittle.virtual"
EXIT_OK, EXIT_FAULT, EXIT_USAGE = 0, 1, 2
OVERRIDE_GROUPS = ("robot.", "sim.")
"""Config keys the virtual Bittle takes from the command line: the robot description and the physics."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=f"python -m {PROG}",
        description="A virtual Petoi Bittle on a pseudo-terminal: the OpenCat firmware's serial protocol with the "
        "sweep's PyBullet Bittle behind it, in real time.",
        epilog=f"The token {REPORT_TOKEN!r} (a line '{REPORT_TOKEN}') answers with the report as one JSON line.",
    )
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="robot.* and sim.* keys of the sweep's config")
    p.add_argument("--board", choices=sorted(DEFAULT_VERSIONS), default="biboard", help="default biboard")
    p.add_argument(
        "--firmware",
        metavar="VERSION",
        help=f"version it reports (default {DEFAULT_VERSIONS['nyboard']} NyBoard, {DEFAULT_VERSIONS['biboard']} "
        f"BiBoard); the gyro tokens follow it: a BiBoard before {BIBOARD_GB_SINCE} has the old G/g meanings",
    )
    p.add_argument(
        "--model",
        help=f"model it reports (default {DEFAULT_MODELS['nyboard']!r} NyBoard, {DEFAULT_MODELS['biboard']!r} BiBoard)",
    )
    p.add_argument("--speed", type=float, default=1.0, metavar="F", help="times real time, board timings alike")
    _add_outputs(p)
    p.add_argument(
        "--boot-s",
        type=float,
        default=DEFAULT_BOOT_S,
        metavar="S",
        help=f"NyBoard: s from the port opening (a reset) to its banner (default {DEFAULT_BOOT_S:g})",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="N",
        help="draws the postures' random shift (default 0); a sweep trial's seed draws its kbalance as the trial did",
    )
    p.add_argument(
        "--start",
        choices=("rest", "balance"),
        default="rest",
        help="the robot when it starts: rest (powered on: the firmware rests it) or balance (stood up before, as a "
        "sweep's trial spawns it; a NyBoard still resets to rest when the port opens)",
    )
    p.add_argument("--exit-after", type=float, metavar="S", help="stop after S s of board time")
    p.add_argument(
        "--link",
        type=Path,
        metavar="PATH",
        help="a symbolic link to the port at PATH while it runs (e.g. /dev/ttyUSB0, as root, for tools that look "
        "for a USB port: Petoi's serialMaster); removed at exit; a file there that is not a link is kept",
    )
    _add_faults(p.add_argument_group("faults"))
    return p


def _add_outputs(p) -> None:
    """What the virtual Bittle writes at exit: its report, a GIF, a video from above."""
    p.add_argument("--report", type=Path, metavar="FILE", help="write the JSON report here at exit")
    p.add_argument(
        "--gif",
        type=Path,
        metavar="FILE",
        help=f"write a GIF of what the robot did here at exit ({GIF_SIZE[0]}x{GIF_SIZE[1]}, the last "
        f"{GIF_KEEP_S:g} s; drawn after the run, so the board keeps real time)",
    )
    p.add_argument(
        "--video",
        type=Path,
        metavar="FILE",
        help=f"write an MP4 filmed from straight above here at exit ({VIDEO_SIZE[0]}x{VIDEO_SIZE[1]}, "
        f"{VIDEO_FPS:g} fps, the last {GIF_KEEP_S:g} s), the marker of `python -m bittle marker` "
        f"({VIDEO_MARKER_MM:g} mm) on the robot's back: `python -m bittle track FILE --marker-mm "
        f"{VIDEO_MARKER_MM:g}` follows it",
    )


def _add_faults(f) -> None:
    """The faults a virtual board can be told to show (:class:`bittle.virtual.rules.Faults`)."""
    f.add_argument("--drop-echo", type=int, action="append", default=[], metavar="N", help="lose the N-th L echo")
    f.add_argument("--no-frame-echo", action="store_true", help="run L frames but never echo them")
    f.add_argument("--silent-query", action="store_true", help="read '?' and answer nothing")
    f.add_argument("--late-banner", type=float, metavar="S", help="the boot banner S s after the port opens")
    f.add_argument("--reset-after", type=int, metavar="N", help="reset (brown-out) after the N-th L frame")
    f.add_argument(
        "--byte-gaps", metavar="N:MS", help="a pause of MS ms after every N bytes on the wire, as over Bluetooth"
    )
    f.add_argument(
        "--uart-bytes",
        type=int,
        metavar="N",
        help="receive buffer of N bytes (smaller than the board's: one already partly full)",
    )
    f.add_argument(
        "--gb-ignored", action="store_true", help=f"BiBoard from {BIBOARD_GB_SINCE}: gb/gB leave balance unchanged"
    )
    f.add_argument("--gyro-off", action="store_true", help="boot with gyro balance off")
    f.add_argument("--no-imu", action="store_true", help="a board whose IMU prints nothing (absent, or its gyro off)")


def _err(message: str) -> None:
    sys.stderr.write(f"{PROG}: {' '.join(str(message).split())}\n")
    sys.stderr.flush()


def options_of(args: argparse.Namespace) -> Options:
    """The checked options; ValueError (one line, naming the option) on a bad value."""
    if not (math.isfinite(args.speed) and 0 < args.speed <= 100):
        raise ValueError(f"--speed must be in (0, 100] times real time, got {args.speed!r}")
    if not (math.isfinite(args.boot_s) and 0 <= args.boot_s <= 60):
        raise ValueError(f"--boot-s must be within 0..60 s, got {args.boot_s!r}")
    if args.exit_after is not None and not (math.isfinite(args.exit_after) and args.exit_after > 0):
        raise ValueError(f"--exit-after must be > 0 s, got {args.exit_after!r}")
    for o in args.overrides:
        key = o.split("=", 1)[0].lstrip("+~")
        if "=" not in o or not key.startswith(OVERRIDE_GROUPS):
            raise ValueError(f"overrides must be robot.*=VALUE or sim.*=VALUE keys of the sweep's config, got {o!r}")
    gap_every, gap_s = None, 0.0
    if args.byte_gaps is not None:
        try:
            n, ms = args.byte_gaps.split(":")
            gap_every, gap_s = int(n), float(ms) / 1000.0
        except ValueError:
            raise ValueError(f"--byte-gaps must be N:MS (bytes, then ms), got {args.byte_gaps!r}") from None
    if any(n < 1 for n in args.drop_echo) or (args.reset_after is not None and args.reset_after < 1):
        raise ValueError("--drop-echo and --reset-after count L frames from 1")
    if args.seed < 0:
        raise ValueError(f"--seed must be a whole number >= 0, got {args.seed}")
    if args.late_banner is not None and not (math.isfinite(args.late_banner) and 0 <= args.late_banner <= 60):
        raise ValueError(f"--late-banner must be within 0..60 s, got {args.late_banner!r}")
    faults = Faults(
        answer_query=not args.silent_query,
        echo_frames=not args.no_frame_echo,
        drop_echoes=frozenset(args.drop_echo),
        banner_after_s=args.late_banner,
        reset_after_frames=args.reset_after,
        gb_ignored=args.gb_ignored,
        uart_bytes=args.uart_bytes,
        gap_every_bytes=gap_every,
        gap_s=gap_s,
    )
    options = Options(
        board=args.board,
        firmware=args.firmware,
        model=args.model,
        speed=args.speed,
        overrides=tuple(args.overrides),
        boot_s=args.boot_s,
        seed=args.seed,
        gyro_on=not args.gyro_off,
        faults=faults,
        exit_after_s=args.exit_after,
        start=args.start,
        record_video=args.gif is not None,
        imu=not args.no_imu,
        film=args.video is not None,
    )
    _check_identity(options)
    return options


def _check_identity(options: Options) -> None:
    """ValueError if the firmware is not a version string, or is one of the other board."""
    ident = Identity.of(
        options.model or DEFAULT_MODELS[options.board], options.firmware or DEFAULT_VERSIONS[options.board]
    )
    if ident.rules.name != options.board:
        raise ValueError(
            f"--firmware {ident.version} is a {ident.rules.name} version, not a {options.board} one "
            f"(N... NyBoard, B... BiBoard): give --board {ident.rules.name}, or a {options.board} firmware"
        )


def checked(args: argparse.Namespace) -> tuple[Options, TrialSpec]:
    """The options, the output files, the link and the robot checked at the door; ValueError or ConfigError (one
    line, naming what is wrong) before anything is opened."""
    options = options_of(args)
    for option, path in (("--report", args.report), ("--gif", args.gif), ("--video", args.video)):
        if path is not None and (why := _writable(path, option)) is not None:
            raise ValueError(why)
    if args.link is not None and (why := link_refusal(args.link)) is not None:
        raise ValueError(why)
    return options, robot_spec(options)


def _writable(path: Path, option: str) -> str | None:
    """Why ``option``'s file cannot be written to ``path``, or None; the file is neither made nor touched (it is
    written whole at exit: a run killed before leaves no empty file)."""
    if path.is_dir():
        return f"{option} {path} is a directory"
    if not path.parent.is_dir():
        return f"{option} {path}: folder {path.parent} does not exist"
    try:
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
        with tempfile.TemporaryFile(dir=path.parent):  # the folder takes a new file (written beside, then renamed)
            pass
    except OSError as exc:
        return f"{option} {path} cannot be written: {exc.strerror or exc}"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        options, spec = checked(args)
    except (ValueError, ConfigError) as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    stop: list[str] = []
    if threading.current_thread() is threading.main_thread():
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            signal.signal(getattr(signal, name), lambda signum, _frame: stop.append(signal.Signals(signum).name))
    try:
        virtual = VirtualBittle(options, spec)
    except (PortError, ValueError) as exc:
        _err(f"error: {exc}")
        return EXIT_FAULT
    if args.link is not None:
        try:
            make_link(args.link, virtual.path)
        except OSError as exc:
            virtual.close()
            _err(f"error: cannot make the link {args.link}: {exc.strerror or exc}")
            return EXIT_FAULT
    ident = virtual.identity
    print(virtual.path, flush=True)
    print(
        f"virtual {ident.model} ({ident.rules.name}, firmware {ident.version}) on {virtual.path}"
        + (f" (linked at {args.link})" if args.link is not None else "")
        + f" at {options.speed:g}x real time; open it as a {BAUD} 8N1 serial port. Ctrl-C stops it"
        + (f" and writes {args.report}" if args.report else ""),
        flush=True,
    )
    try:
        virtual.serve(lambda: stop[0] if stop else None)
    finally:
        if args.link is not None:
            remove_link(args.link, virtual.path)
        virtual.pty.close()  # the client sees the line go
        virtual.finish()
        report = virtual.report()
        errors = _write_films(virtual, args)
        virtual.close()
    if args.report is not None:
        try:
            write_report(report, args.report)
        except OSError as exc:
            _err(f"error: cannot write the report to {args.report}: {exc.strerror or exc}")
            return EXIT_FAULT
    r = report["robot"]
    print(
        f"stopped ({virtual.stopped_by}): walked {r['distance_m']:.3f} m forward, {r['lateral_m']:+.3f} m sideways, "
        f"heading {r['heading_rad']:+.2f} rad, falls {r['falls']}; frames received {report['frames']['received']}, "
        f"played {report['frames']['played']}, merged {report['frames']['merged']}"
        + (f"; report {args.report}" if args.report else ""),
        flush=True,
    )
    return EXIT_FAULT if errors else EXIT_OK


def _write_films(virtual: VirtualBittle, args: argparse.Namespace) -> list[str]:
    """Draw the ``--gif`` and ``--video`` the run kept, say each, and return what could not be written."""
    errors = []
    if args.video is not None:
        try:
            n = virtual.write_video(args.video)
            print(
                f"wrote {args.video}: {n} frames at {virtual.gif_fps:g} fps from above, marker "
                f"{virtual.video_marker()} (python -m bittle track {args.video} --marker-mm {VIDEO_MARKER_MM:g})",
                flush=True,
            )
        except (OSError, ValueError) as exc:
            errors.append(f"cannot write the video {args.video}: {getattr(exc, 'strerror', None) or exc}")
    if args.gif is not None:
        try:
            n = virtual.write_gif(args.gif)
            print(f"wrote {args.gif}: {n} frames at {virtual.gif_fps:g} fps", flush=True)
        except (OSError, ValueError) as exc:
            errors.append(f"cannot write the GIF {args.gif}: {getattr(exc, 'strerror', None) or exc}")
    for error in errors:
        _err(f"error: {error}")
    return errors
