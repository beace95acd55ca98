"""What a replay sends: the config's CPG, run through the simulation's own mapping and conversion, as firmware frames.

The angles of a frame are computed exactly as ``sweep.trial`` computes its targets:
``network.outputs -> cpg.joint_angles -> JointConversion.model_angles``, then converted to firmware degrees by
the robot description (:mod:`bittle.convert`). Frame ``i`` is due at ``t_i = i / rate`` (s since the CPG started);
the CPG state is advanced by whole ``cpg.dt`` steps to that time, so at 50 Hz with ``cpg.dt = 1/300 s`` a frame is
the simulation's control step ``i`` of a Bittle trial. The whole sequence is cheap (about 50 us per frame), so it is
computed once before the port opens to check clamping, and again, tick by tick, while streaming.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

import cpg
from sweep.config import (
    TRIAL_GROUPS,
    ConfigError,
    RobotConfig,
    TrialSpec,
    cell_key,
    compose_config,
    derive_seed,
    trial_spec,
)
from sweep.robot import JointConversion

from .convert import ClampTracker, FirmwareMap, JointClamp

BITTLE_OVERRIDES = ("robot=bittle", "grid=none")
"""The project's Bittle description, for configs from a robot without a ``firmware`` section."""
BALANCE_RAD = math.radians(30.0)
"""The firmware's ``balance`` posture: +30 deg on every shoulder and knee (model angles, rad)."""
CLAMP_TOLERANCE_DEG = 3
"""deg of clamping accepted without ``--allow-clamp``: within the firmware's own +-3-5 deg posture jitter."""
MAX_RATE_HZ = 100.0
"""Hz; each L frame blocks the BiBoard for 16-24 ms while it ramps the servos, so faster frames only queue up."""


@dataclass(frozen=True)
class ReplayPlan:
    """A checked config with the replay's own settings: what to run, how to convert it, how fast and how long."""

    spec: TrialSpec  # the config's trial, with the replay's amplitude ramp
    firmware: FirmwareMap
    conversion: JointConversion
    rate_hz: float
    duration_s: float
    seed: int
    config_ramp_s: float  # the config's own cpg.ramp_s (the simulation's)
    tuned_on: str | None  # name of the robot the config was tuned on, if not one with a firmware section
    config_key: str  # hash of the trial part of the config: the sweep's cell key of this config

    @property
    def n_frames(self) -> int:
        return round(self.duration_s * self.rate_hz)

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    def other_body_warning(self) -> str | None:
        """The warning to print when the config's mapping was tuned on another robot than the Bittle."""
        if self.tuned_on is None:
            return None
        return (
            f"warning: this config was tuned on robot {self.tuned_on!r}, not on the Bittle: its mapping is converted "
            "with the Bittle's description (conf/robot/bittle.yaml), so expect a different gait, or a fall"
        )


@dataclass(frozen=True)
class Frame:
    index: int
    t_s: float  # s since the CPG started, when the frame is due
    angles: np.ndarray  # (16,) int, firmware degrees, clamped to the safe limits
    excess: np.ndarray  # (16,) int, deg removed by clamping (signed)


@dataclass(frozen=True)
class PlanCheck:
    """The whole frame sequence, summarised before any byte is sent."""

    n_frames: int
    lowest_deg: np.ndarray  # (16,) int, per joint, after clamping
    highest_deg: np.ndarray  # (16,)
    clamps: list[JointClamp]
    first_frame_from_balance_deg: int  # largest |first frame - balance| over the leg joints

    @property
    def worst_clamp_deg(self) -> int:
        return max((abs(c.excess_deg) for c in self.clamps), default=0)


def bittle_robot() -> RobotConfig:
    """The project's Bittle description (``conf/robot/bittle.yaml``), typed and checked."""
    return trial_spec(compose_config(list(BITTLE_OVERRIDES))).robot


def load_config(path: Path | str) -> dict:
    """The trial groups (gait, cpg, mapping, robot, sim, trial) of a resolved config file; other keys ignored."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {path} not found: expected a resolved config such as <run>/best.yaml")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold a mapping of config groups, got {type(data).__name__}")
    missing = [g for g in TRIAL_GROUPS if g not in data]
    if missing:
        raise ConfigError(f"{path} lacks the config groups {', '.join(missing)} (expected {', '.join(TRIAL_GROUPS)})")
    try:  # resolves interpolations between trial groups, if a file kept any
        return OmegaConf.to_container(OmegaConf.create({g: data[g] for g in TRIAL_GROUPS}), resolve=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"{path}: {exc}") from None


DEFAULT_RAMP_S = 2.0
"""s of amplitude ramp-in when neither the command line nor the config sets one: start from a stand."""


def make_plan(
    config: dict,
    rate_hz: float = 50.0,
    duration_s: float = 10.0,
    ramp_s: float | None = None,
    seed: int | None = None,
) -> ReplayPlan:
    """Check a config and the replay's settings; ConfigError naming what is wrong.

    ``ramp_s`` defaults to the config's ``cpg.ramp_s`` (when > 0, as the Bittle's is) else DEFAULT_RAMP_S;
    ``seed`` to the seed of the sweep's first trial of this cell: then frame k is that trial's control step k.
    """
    if seed is None:
        seed = derive_seed(cell_key(config), 0)
    if ramp_s is None:
        configured = float(config.get("cpg", {}).get("ramp_s") or 0.0)
        ramp_s = configured if configured > 0 else DEFAULT_RAMP_S
    if not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
        raise ConfigError(f"--rate must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"--duration must be > 0 s, got {duration_s!r}")
    if round(duration_s * rate_hz) < 1:
        raise ConfigError(f"--duration {duration_s!r} s at {rate_hz!r} Hz is less than one frame")
    if not (math.isfinite(ramp_s) and ramp_s >= 0):
        raise ConfigError(f"--ramp must be >= 0 s, got {ramp_s!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"--seed must be an integer >= 0, got {seed!r}")
    spec = trial_spec(config)
    robot, tuned_on = spec.robot, None
    if robot.firmware is None:
        tuned_on, robot = robot.name, bittle_robot()
    firmware = FirmwareMap.of(robot.firmware)
    return ReplayPlan(
        spec=dataclasses.replace(spec, hopf=dataclasses.replace(spec.hopf, ramp_s=float(ramp_s))),
        firmware=firmware,
        conversion=JointConversion.of(robot),
        rate_hz=float(rate_hz),
        duration_s=float(duration_s),
        seed=seed,
        config_ramp_s=spec.hopf.ramp_s,
        tuned_on=tuned_on,
        config_key=cell_key(config),
    )


def frames(plan: ReplayPlan) -> Iterator[Frame]:
    """The frames of a replay, in order, computed one at a time (the CPG runs as they are drawn)."""
    spec = plan.spec
    net = cpg.HopfNetwork(spec.hopf, spec.coupling, spec.integrator)
    x, y = cpg.initial_state(plan.seed, spec.init_scale)
    x, y = net.advance(x, y, spec.cpg_dt, 0)  # numba compiles (or loads) the integrator here, not at a tick
    done = 0  # CPG steps taken
    for i in range(plan.n_frames):
        t = i / plan.rate_hz
        target = round(t / spec.cpg_dt)
        if target > done:
            x, y = net.advance(x, y, spec.cpg_dt, target - done)
            done = target
        hip, knee = cpg.joint_angles(*net.outputs(x, y, t), spec.mapping)
        angles, excess = plan.firmware.clamp(plan.firmware.degrees(*plan.conversion.model_angles(hip, knee)))
        yield Frame(index=i, t_s=t, angles=angles, excess=excess)


def balance_degrees(fw: FirmwareMap) -> np.ndarray:
    """The firmware array of the ``balance`` posture (model angles +30 deg on all eight joints), not clamped."""
    return fw.degrees(np.full(4, BALANCE_RAD), np.full(4, BALANCE_RAD))


def check_plan(plan: ReplayPlan) -> PlanCheck:
    """Run the whole sequence once: ranges, clamping per joint, and the jump from ``balance`` to the first frame."""
    tracker = ClampTracker(plan.firmware)
    lowest = highest = first = None
    n = 0
    for f in frames(plan):
        tracker.add(f.excess, f.t_s)
        if first is None:
            first, lowest, highest = f.angles, f.angles.copy(), f.angles.copy()
        np.minimum(lowest, f.angles, out=lowest)
        np.maximum(highest, f.angles, out=highest)
        n += 1
    legs = np.concatenate((plan.firmware.hip_index, plan.firmware.knee_index))
    jump = int(np.max(np.abs(first[legs] - balance_degrees(plan.firmware)[legs])))
    return PlanCheck(n, lowest, highest, tracker.report(), jump)


class ClampRefused(ConfigError):
    """The config's angles would need clamping beyond CLAMP_TOLERANCE_DEG; the message names the joints."""


def refuse_clamping(check: PlanCheck, allow_clamp: bool) -> None:
    """Raise ClampRefused unless every joint stays within CLAMP_TOLERANCE_DEG of its limits, or ``allow_clamp``."""
    if allow_clamp or check.worst_clamp_deg <= CLAMP_TOLERANCE_DEG:
        return
    over = [c for c in check.clamps if abs(c.excess_deg) > CLAMP_TOLERANCE_DEG]
    raise ClampRefused(
        f"refused: the angles would need clamping by more than {CLAMP_TOLERANCE_DEG} deg: "
        + "; ".join(c.describe() for c in over)
        + " (pass --allow-clamp to send them clamped)"
    )
