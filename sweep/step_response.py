"""``python -m sweep.step_response step``: the model's servo step response, the body held in the air.

One joint is stepped from the standing pose by ``--step-deg`` through the robot's actuator (dead time, board,
servo) and its angle is read every physics step. Reported, as the last line: ``t63_ms`` (from the first motion to
63 % of the step: the lag), ``slew_deg_s`` (the peak joint speed), ``dead_ms`` (from the command to the first
motion, 2 % of the step). The numbers to compare with are in conf/robot/bittle.yaml (bittlejuice's measurements).
"""

from __future__ import annotations

import argparse
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from opencat.motion import BOARDS
from sweep.config.compose import compose_config, options
from sweep.config.errors import ConfigError
from sweep.trial.model import resolve_urdf
from sweep.trial.spec import trial_spec

ONSET_FRAC = 0.02
"""The joint has started to move once it has covered this share of the step (2 %: above the solver's jitter)."""
STAND_HEIGHT_M = 0.3
"""m: the base is held at least this high, far above the Bittle's feet (legs 94 mm)..."""
AIR_HEIGHTS = 2.0
"""...and at least this many standing heights (robot.nominal_height_m) high: the Laikago's legs are 0.45 m."""
MAX_STEP_DEG = 90.0
"""deg: the largest step of a joint the URDF gives no limits (a servo's step response, not a swing round)."""
SETTLE_S = 0.5
"""s holding the standing pose before the step, for the servos to come to rest."""
RECORD_S = 0.6
"""s recorded after the step: a 60 deg step through a BiBoard takes about 0.3 s."""


@dataclass(frozen=True)
class StepResponse:
    t_s: np.ndarray  # (n,) s since the command
    angle_deg: np.ndarray  # (n,) the joint's angle, deg
    start_deg: float
    step_deg: float
    t63_ms: float
    slew_deg_s: float
    dead_ms: float


def analyse(t_s: np.ndarray, angle_deg: np.ndarray, start_deg: float, step_deg: float) -> StepResponse:
    """Dead time, t63 and peak slew of a recorded step (pure numpy; NaN for what the record never reaches)."""
    moved = (angle_deg - start_deg) / step_deg  # 0 -> 1
    dt = float(t_s[1] - t_s[0])

    def first(frac: float) -> float:
        hit = np.flatnonzero(moved >= frac)
        return float(t_s[hit[0]]) if hit.size else math.nan

    onset = first(ONSET_FRAC)
    speed = np.abs(np.diff(angle_deg)) / dt
    return StepResponse(
        t_s,
        angle_deg,
        start_deg,
        step_deg,
        t63_ms=(first(1 - math.exp(-1)) - onset) * 1e3,
        slew_deg_s=float(speed.max()) if speed.size else math.nan,
        dead_ms=onset * 1e3,
    )


def urdf_limits_deg(urdf: Path, joint: str) -> tuple[float, float] | None:
    """The URDF's (lower, upper) limits of ``joint`` in degrees, or None where it gives none (lower >= upper)."""
    for j in ET.parse(urdf).getroot().iter("joint"):
        limit = j.find("limit")
        if j.get("name") == joint and limit is not None:
            lo, hi = float(limit.get("lower", 0)), float(limit.get("upper", 0))
            return (math.degrees(lo), math.degrees(hi)) if lo < hi else None
    return None


def check_step(joint: str, start_deg: float, step_deg: float, limits_deg: tuple[float, float] | None) -> None:
    """ConfigError naming --step-deg unless the step ends within the joint's limits (or MAX_STEP_DEG without)."""
    if limits_deg is None:
        if abs(step_deg) > MAX_STEP_DEG:
            raise ConfigError(
                f"--step-deg must be within +-{MAX_STEP_DEG:g} deg ({joint} has no URDF limits), got {step_deg!r}"
            )
        return
    lo, hi = limits_deg
    if not lo <= start_deg + step_deg <= hi:
        raise ConfigError(
            f"--step-deg must end within {joint}'s limits [{lo:.1f}, {hi:.1f}] deg from its standing "
            f"{start_deg:.1f} deg (between {lo - start_deg:.1f} and {hi - start_deg:.1f}), got {step_deg!r}"
        )


def step_response(robot: str, joint: str, step_deg: float, board: str | None = None) -> StepResponse:
    """Step ``joint`` of ``robot`` (a conf/robot option) by ``step_deg`` from its standing pose, body in the air."""
    from sweep.trial.world import World  # the engine only when measuring

    if robot not in options("robot"):
        raise ConfigError(f"--robot must be one of {', '.join(options('robot'))}, got {robot!r}")
    spec = trial_spec(compose_config([f"robot={robot}"]))
    rcfg = spec.robot
    if board is not None:
        if board not in BOARDS:
            raise ConfigError(f"--board must be one of {', '.join(BOARDS)}, got {board!r}")
        if rcfg.board is None:
            raise ConfigError(f"--board: robot {robot!r} has no firmware board (robot.board is null)")
        rcfg = replace(rcfg, board=replace(rcfg.board, name=board, pass_s=None))
    world = World(rcfg, spec.sim)
    try:
        legs = world.driven[: len(world.standing_targets())]  # the leg joints; the rest are held fixed
        if joint not in world.joint_index or world.joint_index[joint] not in legs:
            names = [n for n, j in world.joint_index.items() if j in legs]
            raise ConfigError(f"--joint must be a leg joint of {robot}, got {joint!r} (joints: {', '.join(names)})")
        i = legs.index(world.joint_index[joint])
        world.reset()
        world.fix_base(max(STAND_HEIGHT_M, AIR_HEIGHTS * rcfg.nominal_height_m))
        pose = world.standing_targets()
        world.hold(pose)
        dt = spec.sim.dt
        _, angles = world.advance(round(SETTLE_S / dt))
        start = math.degrees(angles[i])
        check_step(joint, start, step_deg, urdf_limits_deg(resolve_urdf(rcfg), joint))
        target = pose.copy()
        target[i] += math.radians(step_deg)
        world.command(target)
        n = round(RECORD_S / dt)
        trace = [start]
        for _ in range(n):
            _, angles = world.advance(1)
            trace.append(math.degrees(angles[i]))
    finally:
        world.close()
    return analyse(np.arange(n + 1) * dt, np.array(trace), start, step_deg)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sweep.step_response", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    step = sub.add_parser("step", help="a step on one joint, the body held in the air")
    step.add_argument("--robot", default="bittle", help="a conf/robot option (default: bittle)")
    step.add_argument("--joint", default="LF_knee", help="a driven joint of the model (default: LF_knee)")
    step.add_argument("--step-deg", type=float, default=30.0, help="deg, the step (default 30)")
    step.add_argument("--board", choices=sorted(BOARDS), help="the firmware board (default: the robot's, robot.board)")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.step_deg) and args.step_deg != 0):
        parser.error(f"--step-deg must be a finite number of degrees other than 0, got {args.step_deg!r}")
    try:
        r = step_response(args.robot, args.joint, args.step_deg, args.board)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    board = args.board or "the robot's (robot.board)"
    print(f"{args.robot} {args.joint}: {r.start_deg:.1f} -> {r.start_deg + r.step_deg:.1f} deg, board {board}")
    if not all(math.isfinite(v) for v in (r.t63_ms, r.slew_deg_s, r.dead_ms)):
        reached = float(np.max((r.angle_deg - r.start_deg) / r.step_deg))
        print(
            f"error: the joint did not reach 63 % of the step within {RECORD_S:g} s (it covered {reached:.0%}): "
            "no step response to report",
            file=sys.stderr,
        )
        return 1
    print(f"t63_ms={r.t63_ms:.1f} slew_deg_s={r.slew_deg_s:.0f} dead_ms={r.dead_ms:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
