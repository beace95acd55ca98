"""Command line of ``python -m bittle``: ``replay <best.yaml> --port P`` and ``pose balance|rest --port P``.

Exit status: 0 done, 1 a fault of the link or the board (one-line message, robot sent to rest if it had moved),
2 a bad command line or config (nothing sent), 130 interrupted (Ctrl-C; robot sent to rest if it had moved).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

import serial

from sweep.commands import python_command
from sweep.config.errors import ConfigError
from sweep.trial.joint_map import FirmwareMap

from .config_file import load_config, project_bittle
from .dry_run import describe_plan, write_dry_run
from .link import (
    ACCEPTED_MODELS,
    DEFAULT_TIMING,
    LinkError,
    LinkTiming,
    bluetooth_warning,
    is_bluetooth_port,
    list_ports_text,
)
from .pace import forecasts, pace_lines
from .plan import ClampRefused, balance_degrees, check_plan, make_plan, refuse_clamping
from .replay import POSES, PoseSession, ReplaySession, Session
from .stream import TickHook

EXIT_OK = 0
EXIT_FAULT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's convention
MAX_DURATION_S = 3600.0
"""s, the longest replay: about what a Bittle's battery lasts walking (its makers say 1 hour of play); a dry run
of it at 50 Hz is 180 000 frames. Longer is a typo (1e9 s is 31 years of frames), refused before any work."""

PROG = "bittle"
ALLOW_MODEL = dict(
    action="append",
    default=[],
    metavar="MODEL",
    help=f"also accept this model as the board reports it (only {' and '.join(ACCEPTED_MODELS)} by default), "
    "e.g. 'Bittle X+Arm'; its joints and balance may differ from conf/robot/bittle.yaml",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=f"python -m {PROG}", description="Replay a CPG gait on a Petoi Bittle.")
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("replay", help="stream a config's CPG gait to the robot in real time")
    r.add_argument("config", nargs="?", type=Path, help="resolved config, e.g. outputs/<run>/best.yaml")
    r.add_argument("--port", help="serial port of the robot, e.g. /dev/ttyUSB0, /dev/cu.usbserial-110, COM3")
    r.add_argument("--duration", type=float, default=10.0, metavar="S", help="seconds of gait (default 10)")
    r.add_argument("--rate", type=float, default=50.0, metavar="HZ", help="frames per second (default 50)")
    r.add_argument(
        "--ramp",
        type=float,
        default=None,
        metavar="S",
        help="amplitude ramp-in from the stand, s (default: the config's cpg.ramp_s if set, else 2)",
    )
    r.add_argument("--dry-run", type=Path, metavar="FILE", help="no robot: write every frame with its time to FILE")
    r.add_argument("--list-ports", action="store_true", help="list serial ports, with a hint for this OS")
    r.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="N",
        help="initial CPG state (default: the seed of the sweep's first trial of this cell, so the frames are its)",
    )
    r.add_argument("--allow-clamp", action="store_true", help="send angles clamped by more than 3 deg to the limits")
    r.add_argument("--allow-model", **ALLOW_MODEL)
    p = sub.add_parser("pose", help="send one posture after the handshake (checks the link)")
    p.add_argument("name", choices=POSES)
    p.add_argument("--port", required=True, help="serial port of the robot")
    p.add_argument("--allow-model", **ALLOW_MODEL)
    return parser


def _terminate_as_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _err(message: str) -> None:
    sys.stderr.write(f"{PROG}: {_one_line(message)}\n")
    sys.stderr.flush()


def _fault(exc: BaseException, session: Session, sent: int | None = None) -> str:
    """One line for an expected fault: what failed, how far the run got, what became of the robot."""
    where = f" after {sent} frames" if sent else ""
    if isinstance(exc, LinkError):
        return f"error: {exc}{where}; {session.rest_note}"
    port = getattr(session, "port_name", "the serial port")
    return f"error: serial link to {port} lost{where} ({exc}); {session.rest_note}"


def _run(session: Session, sent: Callable[[], int | None] = lambda: None) -> int:
    """Run a session; map what ended it to a message and an exit status. The link has sent ``d`` already."""
    try:
        session.run()
    except KeyboardInterrupt:
        n = sent()
        _err(f"interrupted{f' after {n} frames' if n else ''}; {session.rest_note}")
        return EXIT_INTERRUPTED
    except (LinkError, serial.SerialException, OSError) as exc:
        _err(_fault(exc, session, sent()))
        return EXIT_FAULT
    except Exception as exc:  # a bug: keep the traceback, end with the one-line message
        traceback.print_exc()
        _err(f"error: unexpected {type(exc).__name__}: {exc}; {session.rest_note}")
        return EXIT_FAULT
    print(f"done; {session.rest_note}")
    return EXIT_OK


def replay(args: argparse.Namespace, timing: LinkTiming, on_tick: TickHook | None) -> int:
    if args.list_ports:
        print(list_ports_text())
        return EXIT_OK
    if args.config is None:
        _err("error: replay needs a config file, e.g. outputs/latest/best.yaml (or --list-ports)")
        return EXIT_USAGE
    if args.dry_run is None and not args.port:
        _err(
            f"error: replay needs --port <serial port> ({python_command()} -m bittle replay --list-ports), "
            "or --dry-run FILE"
        )
        return EXIT_USAGE
    if args.duration > MAX_DURATION_S:
        _err(
            f"error: --duration must be at most {MAX_DURATION_S:g} s (about a Bittle's battery life walking), "
            f"got {args.duration:g}"
        )
        return EXIT_USAGE
    try:
        plan = make_plan(load_config(args.config), args.rate, args.duration, args.ramp, args.seed)
    except ConfigError as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    if plan.tuned_on is not None:
        _err(
            f"warning: this config was tuned on robot {plan.tuned_on!r}, not on the Bittle: its mapping is converted "
            "with the Bittle's description (conf/robot/bittle.yaml), so expect a different gait, or a fall"
        )
    check = check_plan(plan)  # the whole sequence, before any port is opened
    predicted = forecasts(plan)
    for line in [*describe_plan(plan, check), *pace_lines(predicted)]:
        print(line)
    try:
        refuse_clamping(check, args.allow_clamp)
    except ClampRefused as exc:
        _err(str(exc))
        return EXIT_USAGE
    if args.dry_run is not None:
        try:
            n = write_dry_run(plan, args.dry_run)
        except OSError as exc:
            _err(f"error: cannot write the dry run to {args.dry_run}: {exc.strerror or exc}")
            return EXIT_FAULT
        print(f"dry run: wrote {n} frames to {args.dry_run}; no robot")
        return EXIT_OK
    if is_bluetooth_port(args.port):
        _err(bluetooth_warning(args.port))
    session = ReplaySession(
        plan, args.port, timing=timing, on_tick=on_tick, allow_models=args.allow_model, forecasts=predicted
    )
    return _run(session, lambda: session.report.frames_sent)


def pose(args: argparse.Namespace, timing: LinkTiming) -> int:
    fw = FirmwareMap.of(project_bittle().firmware)
    balance, _ = fw.clamp(balance_degrees(fw))
    if is_bluetooth_port(args.port):
        _err(bluetooth_warning(args.port))
    return _run(PoseSession(args.name, args.port, balance, timing=timing, allow_models=args.allow_model))


def main(
    argv: Sequence[str] | None = None, timing: LinkTiming = DEFAULT_TIMING, on_tick: TickHook | None = None
) -> int:
    """Parse ``argv`` and run; the exit status. ``timing`` and ``on_tick`` are for tests."""
    args = build_parser().parse_args(argv)
    if threading.current_thread() is threading.main_thread():
        # `kill` (SIGTERM) and a closed terminal (SIGHUP) end a run like Ctrl-C does: through the session's
        # exit, which rests the robot
        for name in ("SIGTERM", "SIGHUP"):
            if hasattr(signal, name):
                signal.signal(getattr(signal, name), _terminate_as_interrupt)
    if args.command == "replay":
        return replay(args, timing, on_tick)
    return pose(args, timing)
