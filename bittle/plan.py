"""What a replay sends: the config's controller, the very one a sweep's trial runs, as firmware frames.

Frame ``i`` is due at ``t_i = i / rate`` (s since the controller started); the controller is asked for its
targets at that time (:class:`sweep.trial.controllers.Sensed` with the clock only), and the model angles are
converted to firmware degrees by the robot description (:mod:`sweep.trial.joint_map`). At 50 Hz with
``cpg.dt = 1/300 s`` frame ``i`` is the simulation's control step ``i`` of a Bittle trial with the same seed. The
whole sequence is cheap, so it is computed once before the port opens to check clamping,
and again when streaming.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from sweep.config.errors import ConfigError
from sweep.config.identity import cell_key, trial_seed
from sweep.config.schema import RobotConfig
from sweep.trial.controllers import CpgSpec, Sensed, build_controller
from sweep.trial.joint_map import CLAMP_TOLERANCE_DEG, ClampTracker, FirmwareMap, JointClamp
from sweep.trial.spec import TrialSpec, trial_spec

from .config_file import project_bittle

OPEN_LOOP = ("cpg",)
"""Controllers the replay can stream: they sense only the clock."""
MAX_RATE_HZ = 100.0
"""Hz, the highest planned frame rate accepted. The board's real pace is slower for most gaits: each L frame is a
blocking eased move of (round(largest change / 2) + 1) passes (8 ms each on a BiBoard), see
:mod:`opencat.motion`."""


@dataclass(frozen=True)
class ReplayPlan:
    """A checked config with the replay's own settings: what to run, how to convert it, how fast and how long."""

    spec: TrialSpec  # the config's trial, with the replay's amplitude ramp
    robot: RobotConfig  # the description the angles are converted with (the Bittle's)
    firmware: FirmwareMap
    rate_hz: float
    duration_s: float
    seed: int
    config_ramp_s: float  # the config's own cpg.ramp_s (the simulation's)
    tuned_on: str | None  # name of the robot the config was tuned on, if not one with a firmware section
    config_key: str  # hash of the trial part of the config: the sweep's cell key of this config

    @property
    def gait(self) -> str:
        """The controller, and for a CPG its gait: what the replay plays."""
        c = self.spec.controller
        return c.spec.gait if isinstance(c.spec, CpgSpec) else c.name

    @property
    def ramp_s(self) -> float:
        """s of amplitude ramp-in of the replay (0 for a controller without one)."""
        c = self.spec.controller.spec
        return c.hopf.ramp_s if isinstance(c, CpgSpec) else 0.0

    @property
    def n_frames(self) -> int:
        return round(self.duration_s * self.rate_hz)

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz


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
    spec = trial_spec(config)  # every key from the file, checked: nothing sent to a robot is filled in
    if spec.controller.name == "skill":  # open loop, but a table the firmware plays itself, not a CPG to stream
        raise ConfigError(
            "controller 'skill' plays one of Petoi's frame tables, which the board plays itself: replay it with "
            f"--as-skill (uploaded with K), or send k{spec.controller.spec.skill.name}; the stream is for the CPG "
            f"({', '.join(OPEN_LOOP)})"
        )
    if spec.controller.name not in OPEN_LOOP:
        raise ConfigError(
            f"controller {spec.controller.name!r} closes its loop through the robot's senses; the replay streams "
            f"open loop ({', '.join(OPEN_LOOP)}): rerun its cell with controller=cpg to replay it (the guide's "
            "'Closed-loop CPG' says what closing the loop on the robot needs)"
        )
    if seed is None:
        seed = trial_seed(config, 0)
    configured = spec.controller.spec.hopf.ramp_s if isinstance(spec.controller.spec, CpgSpec) else 0.0
    if ramp_s is None:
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
    robot, tuned_on = spec.robot, None
    if robot.firmware is None:
        tuned_on, robot = robot.name, project_bittle()
    firmware = FirmwareMap.of(robot.firmware)
    c = spec.controller
    if isinstance(c.spec, CpgSpec):
        hopf = dataclasses.replace(c.spec.hopf, ramp_s=float(ramp_s))
        spec = dataclasses.replace(spec, controller=dataclasses.replace(c, spec=dataclasses.replace(c.spec, hopf=hopf)))
    return ReplayPlan(
        spec=spec,
        robot=robot,
        firmware=firmware,
        rate_hz=float(rate_hz),
        duration_s=float(duration_s),
        seed=seed,
        config_ramp_s=configured,
        tuned_on=tuned_on,
        config_key=cell_key(config),
    )


def frames(plan: ReplayPlan) -> Iterator[Frame]:
    """The frames of a replay, in order, computed one at a time: the sweep's own controller, asked at the frame
    times (it senses only the clock here), converted to firmware degrees and clamped."""
    controller = build_controller(plan.spec.controller, plan.robot)
    controller.reset(plan.seed)
    for i in range(plan.n_frames):
        t = i / plan.rate_hz
        q = controller.targets(Sensed.blind(t))
        angles, excess = plan.firmware.clamp(plan.firmware.degrees(q[:4], q[4:8]))
        yield Frame(index=i, t_s=t, angles=angles, excess=excess)


def balance_degrees(fw: FirmwareMap) -> np.ndarray:
    """The firmware array of the ``balance`` posture (the description's ``firmware.balance_deg``), not clamped."""
    return fw.balance_deg.copy()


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
