"""Command line of ``python -m bittle``: ``replay <best.yaml> --port P [--as-skill]``, ``export <best.yaml>``,
``pose balance|rest --port P``, and the subcommands of :mod:`bittle.calibrate_command` and :mod:`bittle.vision.cli`.

Exit status: 0 done, 1 a fault of the link or the board (one-line message, robot sent to rest if it had moved),
2 a bad command line or config (nothing sent), 130 interrupted (Ctrl-C; robot sent to rest if it had moved).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

import serial

from opencat.boards import BIBOARD, BOARD_NAMES
from sweep.commands import python_command
from sweep.config.errors import ConfigError
from sweep.trial.joint_map import FirmwareMap, clamp_refusal

from . import calibrate_command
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
from .prediction import SKILL, STREAM, Prediction, imu_heading_rad, outcome_lines, predict, predicted_line
from .record import Recorder, default_dir, write_measured
from .replay import POSES, PoseSession, ReplaySession, Session, SkillRefused, SkillSession
from .skill_plan import DEFAULT_NAME, SkillPlan, c_array, skill_plan
from .stream import TickHook
from .vision import cli as vision

EXIT_OK = 0
EXIT_FAULT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's convention
MAX_DURATION_S = 3600.0
"""s, the longest replay: about what a Bittle's battery lasts walking (its makers say 1 hour of play); a dry run
of it at 50 Hz is 180 000 frames. Longer is a typo (1e9 s is 31 years of frames), refused before any work."""

PROG = "bittle"
SKILL_BOARD_NAMES = BOARD_NAMES
DEFAULT_RATE_HZ = 50.0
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
    _add_replay(sub)
    _add_export(sub)
    calibrate_command.add_parser(sub)
    vision.add_parsers(sub)
    p = sub.add_parser("pose", help="send one posture after the handshake (checks the link)")
    p.add_argument("name", choices=POSES)
    p.add_argument("--port", required=True, help="serial port of the robot")
    p.add_argument("--allow-model", **ALLOW_MODEL)
    return parser


def _add_replay(sub) -> None:
    r = sub.add_parser("replay", help="stream a config's CPG gait to the robot, or upload it as a skill (--as-skill)")
    r.add_argument("config", nargs="?", type=Path, help="resolved config, e.g. outputs/<run>/best.yaml")
    r.add_argument("--port", help="serial port of the robot, e.g. /dev/ttyUSB0, /dev/cu.usbserial-110, COM3")
    r.add_argument("--duration", type=float, default=10.0, metavar="S", help="seconds of gait (default 10)")
    how = r.add_mutually_exclusive_group()
    how.add_argument(
        "--as-skill",
        action="store_true",
        help="upload the gait once as a skill the board plays at its own pace (K), instead of streaming frames "
        "(the default for a config swept with robot.delivery=skill)",
    )
    how.add_argument(
        "--stream", action="store_true", help="stream L frames even if the config was swept with robot.delivery=skill"
    )
    r.add_argument(
        "--board",
        choices=SKILL_BOARD_NAMES,
        help="with --as-skill: the board to plan for (a dry run: default the config's robot.board.name; a live "
        "replay: default both, and the board that answers gets its own table; with --board only that board)",
    )
    r.add_argument("--rate", type=float, default=None, metavar="HZ", help="frames per second (default 50)")
    r.add_argument(
        "--ramp",
        type=float,
        default=None,
        metavar="S",
        help="amplitude ramp-in from the stand, s (default: the config's cpg.ramp_s if set, else 2)",
    )
    r.add_argument(
        "--dry-run",
        type=Path,
        metavar="FILE",
        help="no robot: write every frame with its time to FILE (with --as-skill: the skill as a C array)",
    )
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
    _add_record_options(r)


def _add_record_options(r) -> None:
    """Where a live replay's record goes, and what the user measured (bittle/record.py)."""
    r.add_argument(
        "--record",
        type=Path,
        metavar="DIR",
        help="write the replay's record here (default: <the config's run>/replays/<time>/): commands, echoes, IMU",
    )
    r.add_argument("--walked-m", type=float, metavar="M", help="distance the robot walked, m (measured.yaml)")
    r.add_argument("--surface", metavar="TEXT", help="the floor it walked on, e.g. 'fabric mat' (measured.yaml)")
    r.add_argument(
        "--no-imu", action="store_true", help="do not turn the board's IMU print on (the record then has no samples)"
    )


def _add_export(sub) -> None:
    e = sub.add_parser("export", help="write the gait as a skill (C array) for a board's firmware or Skill Composer")
    e.add_argument("config", type=Path, help="resolved config, e.g. outputs/<run>/best.yaml")
    e.add_argument(
        "--board", choices=SKILL_BOARD_NAMES, help="the board whose pace the table is for (default: the config's)"
    )
    e.add_argument("-o", "--output", type=Path, metavar="FILE", help="write to FILE (default: standard output)")
    e.add_argument(
        "--name", help=f"the skill's name in the C array (default: a Petoi skill's own name, else {DEFAULT_NAME})"
    )
    e.add_argument("--allow-clamp", action="store_true", help="export angles clamped by more than 3 deg")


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
    except SkillRefused as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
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


def _record_refusal(args: argparse.Namespace) -> str | None:
    """Why the record options cannot be used (one line), or None."""
    w = getattr(args, "walked_m", None)
    if w is not None and not math.isfinite(w):
        return f"error: --walked-m must be a finite number of metres, got {w!r}"
    d = getattr(args, "record", None)
    if d is not None and d.exists() and not d.is_dir():
        return f"error: --record {d} is a file, not a directory"
    if d is not None and (d / "record.yaml").exists():
        return f"error: --record {d} holds a record already; choose another directory"
    return None


def _recorder(args: argparse.Namespace, delivery: str, gait: str, duration_s: float, key: str) -> Recorder:
    config = Path(args.config).resolve()
    directory = args.record if args.record is not None else default_dir(config.parent)
    return Recorder(
        Path(directory),
        meta={
            "delivery": delivery,
            "gait": gait,
            "duration_s": float(duration_s),
            "config": str(config),
            "config_key": key,
            "port": args.port,
        },
    )


def _finish_record(recorder: Recorder, session: Session, args: argparse.Namespace) -> None:
    """Write the record of a session that opened the port, and what the user measured; say where."""
    if session.link is None:
        return
    try:
        path = recorder.write()
        if args.walked_m is not None or args.surface is not None:
            write_measured(path, args.walked_m, args.surface)
    except OSError as exc:
        _err(f"error: cannot write the record to {recorder.directory}: {exc.strerror or exc}")
        return
    n = len(recorder.imu)
    why = "" if n else f" ({recorder.meta.get('imu_reason') or 'the board printed no IMU line'})"
    print(f"record: {path} ({len(recorder.commands)} commands, {n} IMU samples{why})")


def _print_outcome(
    status: int, sweep_said: Prediction | str, duration_s: float, recorder: Recorder, args: argparse.Namespace
) -> None:
    """What a replay that ran to its end did (the IMU's heading, --walked-m) beside what the sweep predicted."""
    if status != EXIT_OK:
        return
    heading = imu_heading_rad(recorder.imu, recorder.motion_start_s)
    for line in outcome_lines(sweep_said, duration_s, heading, args.walked_m):
        print(line)


def _gait_name(config: dict) -> str:
    """The gait a config plays: a skill's name, else the CPG's gait."""
    controller = config.get("controller") or {}
    if controller.get("name") == "skill":
        return str(controller.get("skill") or "skill")
    return str((config.get("gait") or {}).get("name", controller.get("name", "")))


def _replay_refusal(args: argparse.Namespace) -> str | None:
    """Why the replay's command line cannot run (one line), or None."""
    if args.config is None:
        return "error: replay needs a config file, e.g. outputs/latest/best.yaml (or --list-ports)"
    if args.dry_run is None and not args.port:
        return (
            f"error: replay needs --port <serial port> ({python_command()} -m bittle replay --list-ports), "
            "or --dry-run FILE"
        )
    if (refusal := _record_refusal(args)) is not None:
        return refusal
    if args.duration > MAX_DURATION_S:
        return (
            f"error: --duration must be at most {MAX_DURATION_S:g} s (about a Bittle's battery life walking), "
            f"got {args.duration:g}"
        )
    return None


def replay(args: argparse.Namespace, timing: LinkTiming, on_tick: TickHook | None) -> int:
    if args.list_ports:
        print(list_ports_text())
        return EXIT_OK
    if (refusal := _replay_refusal(args)) is not None:
        _err(refusal)
        return EXIT_USAGE
    if args.as_skill or (not args.stream and _config_delivery(args.config) == "skill"):
        return replay_skill(args, timing)
    if args.board is not None:
        _err("error: --board applies to --as-skill (a stream's frames do not depend on the board)")
        return EXIT_USAGE
    rate = DEFAULT_RATE_HZ if args.rate is None else args.rate
    try:
        plan = make_plan(load_config(args.config), rate, args.duration, args.ramp, args.seed)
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
    sweep_said = predict(load_config(args.config), args.config, STREAM)
    for line in [*describe_plan(plan, check), *pace_lines(predicted), predicted_line(sweep_said, plan.duration_s)]:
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
    recorder = _recorder(args, "stream", plan.gait, plan.duration_s, plan.config_key)
    session = ReplaySession(
        plan,
        args.port,
        timing=timing,
        on_tick=on_tick,
        allow_models=args.allow_model,
        forecasts=predicted,
        recorder=recorder,
        imu=not args.no_imu,
    )
    try:
        status = _run(session, lambda: session.report.frames_sent)
    finally:
        _finish_record(recorder, session, args)
    _print_outcome(status, sweep_said, plan.duration_s, recorder, args)
    return status


def _config_delivery(path: Path) -> str | None:
    """The config's ``robot.delivery`` (None if unset or unreadable: the stream path reports a bad file)."""
    try:
        robot = load_config(path).get("robot") or {}
    except ConfigError:
        return None
    return robot.get("delivery") if isinstance(robot, dict) else None


def _config_board(config: dict) -> str:
    board = (config.get("robot") or {}).get("board") or {}
    name = board.get("name") if isinstance(board, dict) else None
    return name if name in SKILL_BOARD_NAMES else BIBOARD


def _clamp_refusal(plan: SkillPlan, allow_clamp: bool) -> str | None:
    sk = plan.skill
    refusal = None if allow_clamp else clamp_refusal(sk.clamped, sk.worst_clamp_deg, f"the {plan.board}'s skill")
    return f"refused: {refusal}; pass --allow-clamp to send them clamped" if refusal else None


def _skill_plans(config: dict, boards: Sequence[str], allow_clamp: bool) -> dict[str, SkillPlan | str]:
    """The skill of each board, or why there is none (one line)."""
    plans: dict[str, SkillPlan | str] = {}
    for board in boards:
        try:
            plan = skill_plan(config, board)
        except ConfigError as exc:
            plans[board] = _one_line(exc)
            continue
        plans[board] = _clamp_refusal(plan, allow_clamp) or plan
    return plans


def replay_skill(args: argparse.Namespace, timing: LinkTiming) -> int:
    """``replay --as-skill``: the sweep's skill table for the board, uploaded with K, played for ``--duration``."""
    for flag, value in (("--rate", args.rate), ("--ramp", args.ramp), ("--seed", args.seed)):
        if value is not None:
            _err(f"error: {flag} does not apply to --as-skill: the board plays the table at its own pace")
            return EXIT_USAGE
    if not (args.duration > 0):
        _err(f"error: --duration must be > 0 s, got {args.duration:g}")
        return EXIT_USAGE
    try:
        config = load_config(args.config)
    except ConfigError as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    dry = args.dry_run is not None
    boards = [args.board or _config_board(config)] if dry or args.board else list(SKILL_BOARD_NAMES)
    plans = _skill_plans(config, boards, args.allow_clamp)
    good = {b: p for b, p in plans.items() if isinstance(p, SkillPlan)}
    if not good:
        _err(f"error: {next(iter(plans.values()))}")
        return EXIT_USAGE
    for board, plan in plans.items():
        for line in plan.describe() if isinstance(plan, SkillPlan) else [f"no skill for the {board}: {plan}"]:
            print(line)
    sweep_said = predict(config, args.config, SKILL)
    print(predicted_line(sweep_said, args.duration))
    if dry:
        plan = good[boards[0]]
        try:
            Path(args.dry_run).write_text(c_array(plan, source=str(args.config)))
        except OSError as exc:
            _err(f"error: cannot write the dry run to {args.dry_run}: {exc.strerror or exc}")
            return EXIT_FAULT
        print(f"dry run: wrote the {plan.board}'s skill ({plan.skill.period} frames) to {args.dry_run}; no robot")
        return EXIT_OK
    if is_bluetooth_port(args.port):
        _err(bluetooth_warning(args.port))
    recorder = _recorder(args, "skill", _gait_name(config), args.duration, next(iter(good.values())).config_key)
    session = SkillSession(
        plans,
        args.port,
        args.duration,
        timing=timing,
        allow_models=args.allow_model,
        recorder=recorder,
        imu=not args.no_imu,
    )
    try:
        status = _run(session)
    finally:
        _finish_record(recorder, session, args)
    _print_outcome(status, sweep_said, session.played_s, recorder, args)
    return status


def export(args: argparse.Namespace) -> int:
    """``export``: the skill as a C array, to ``-o FILE`` or standard output."""
    try:
        config = load_config(args.config)
        plan = skill_plan(config, args.board or _config_board(config))
        refusal = _clamp_refusal(plan, args.allow_clamp)
        if refusal:
            raise ConfigError(refusal)
        name = args.name or (plan.skill.name if plan.controller == "skill" else DEFAULT_NAME)
        text = c_array(plan, name, source=str(args.config))
    except ConfigError as exc:
        _err(f"error: {exc}")
        return EXIT_USAGE
    if args.output is None:
        sys.stdout.write(text)
        return EXIT_OK
    try:
        args.output.write_text(text)
    except OSError as exc:
        _err(f"error: cannot write {args.output}: {exc.strerror or exc}")
        return EXIT_FAULT
    print(f"wrote {name} ({plan.skill.period} frames for the {plan.board}) to {args.output}", file=sys.stderr)
    return EXIT_OK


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
    if args.command == "export":
        return export(args)
    if args.command == calibrate_command.COMMAND:
        return calibrate_command.run(args)
    if args.command in vision.COMMANDS:
        return vision.run(args)
    return pose(args, timing)
