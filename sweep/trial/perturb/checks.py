"""The ``perturb`` group checked before the first trial: every value, both ends of each randomised range.

:func:`check_perturb` returns the :class:`PerturbSpec` that :class:`sweep.trial.perturb.runtime.Perturbations`
is built from; nothing here touches a world.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sweep.config.errors import ConfigError
from sweep.config.schema import TERRAINS, PerturbConfig, RobotConfig, SimConfig, TrialConfig
from sweep.config.typed import fail, positive, steps_per

TERRAIN_REACH_BL_PER_S = 4.0
"""The terrain reaches as far ahead as this speed (body lengths a second) goes in the trial (the fastest cells of
either robot make about 3); past it, and past its sides (0.3 of that reach), there is no floor."""
TERRAIN_SIDE = 0.3
CELLS_PER_FEATURE = 4
"""Heightfield vertices per feature (bump width or box side); a box's edge is a ramp of one cell."""
MAX_TERRAIN_VERTICES = 2_000_000
MAX_SLOPE_DEG = 30.0
VECTORS = ("push_dv", "com_offset_m")
"""Keys holding three numbers [forward, left, up] (body frame)."""
NOT_RANDOMIZED = ("randomize", "terrain")


class NotApplicable(ConfigError):
    """A perturbation the trial's delivery gives nothing to act on: refused for the trial, and a robustness suite
    shows its condition as not applicable rather than as met (``reason``: why, without the remedy)."""

    def __init__(self, message: str, reason: str) -> None:
        super().__init__(message)
        self.reason = reason


def check_board_played(p: PerturbConfig) -> None:
    """NotApplicable if ``p`` delays commands of a gait the board plays (``robot.delivery=skill``).

    ``perturb.latency_s`` holds back the host's commands; the board gets none once it plays its table, so the
    latency would only shift the start of a periodic gait (the servo's own dead time, robot.motor.latency_s less
    robot.board.link_latency_s, is in every such trial). A drawn latency would be drawn, stored and never applied.
    """
    why = "delays the host's commands, and a gait the board plays (robot.delivery=skill) gets none once it starts"
    if p.latency_s > 0:
        reason = f"perturb.latency_s {why}"
        raise NotApplicable(
            f"{reason}: set perturb.latency_s=0, or stream the gait (robot.delivery=stream); got {p.latency_s!r}",
            reason,
        )
    drawn = ranges(p).get("latency_s")
    if drawn is not None and drawn[1] > 0:
        reason = f"perturb.randomize.latency_s {why}, so its draw would be stored and never applied"
        raise NotApplicable(
            f"{reason}: take it out with ~perturb.randomize.latency_s, or stream the gait (robot.delivery=stream); "
            f"got {list(drawn)}",
            reason,
        )


@dataclass(frozen=True)
class PerturbSpec:
    """The checked ``perturb`` group of a trial, with what it needs of the rest of the trial."""

    config: PerturbConfig
    dt: float  # s, physics step: latency is whole steps of it
    duration_s: float  # s of the run phase: pushes are due within it, the terrain reaches beyond it
    nominal_height_m: float  # m, the robot's standing height (terrain amplitudes must stay below it)


@dataclass(frozen=True)
class _Trial:
    """What the values of the group are checked against: the trial's physics step, robot height and run phase."""

    dt: float  # s, physics step
    control_s: float  # s, control period (sim.dt * sim.control_every): no event is finer than a control step
    height_m: float  # m, robot.nominal_height_m
    duration_s: float  # s, trial.duration_s: events are due within it


def _check_events(p: PerturbConfig, drawn: dict[str, Any], t: _Trial) -> None:
    """A push must be able to fall within the run phase (one after it would leave the row unpushed but reporting its
    impulse), and pushes repeat no faster than the control loop runs. Drawn keys are checked at their ranges' low
    ends (a draw past the run is not pushed, and its row says so) and named as ``perturb.randomize.<key>``."""

    def value(name: str) -> tuple[str, Any]:
        if name in drawn:
            return f"perturb.randomize.{name}", drawn[name][0]
        return f"perturb.{name}", getattr(p, name)

    can_push = any(lo or hi for lo, hi in drawn["push_dv"]) if "push_dv" in drawn else any(p.push_dv)
    key, at = value("push_at_s")
    if can_push and not at < t.duration_s:
        fail(key, f"within the trial's run phase (before trial.duration_s = {t.duration_s:g} s)", at)
    key, every = value("push_every_s")
    if can_push and every is not None and every < t.control_s - 1e-12:
        fail(key, f">= the control period ({t.control_s:g} s, sim.dt * sim.control_every)", every)


def _check_values(p: PerturbConfig, prefix: str, t: _Trial, whole_latency: bool = True) -> None:
    def key(name: str) -> str:
        return f"{prefix}.{name}"

    dt, height_m = t.dt, t.height_m

    for name, unit in (
        ("push_dv", "velocities [forward, left, up] in m/s"),
        ("com_offset_m", "lengths [forward, left, up] in m"),
    ):
        v = getattr(p, name)
        if len(v) != 3 or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
            fail(key(name), f"a vector of 3 {unit} (body frame)", list(v))
    if np.linalg.norm(p.com_offset_m) >= height_m:
        fail(
            key("com_offset_m"),
            f"shorter than the robot's height ({height_m:g} m, robot.nominal_height_m)",
            list(p.com_offset_m),
        )
    positive(key("push_at_s"), p.push_at_s, allow_zero=True)
    if p.push_every_s is not None:
        positive(key("push_every_s"), p.push_every_s)
    if p.ground_friction is not None:
        positive(key("ground_friction"), p.ground_friction, allow_zero=True)
    if not (math.isfinite(p.restitution) and 0 <= p.restitution <= 1):
        fail(key("restitution"), "between 0 and 1", p.restitution)
    positive(key("mass_scale"), p.mass_scale)
    positive(key("added_mass_kg"), p.added_mass_kg, allow_zero=True)
    positive(key("added_mass_frac"), p.added_mass_frac, allow_zero=True)
    positive(key("motor_strength"), p.motor_strength)
    if p.max_speed_rad_s is not None:
        positive(key("max_speed_rad_s"), p.max_speed_rad_s)
    positive(key("latency_s"), p.latency_s, allow_zero=True)
    if p.latency_s > 0 and whole_latency:
        steps_per(key("latency_s"), p.latency_s, "sim.dt", dt)
    if p.terrain not in TERRAINS:
        fail(key("terrain"), f"one of {', '.join(TERRAINS)}", p.terrain)
    positive(key("terrain_amplitude_m"), p.terrain_amplitude_m, allow_zero=True)
    if p.terrain_amplitude_m >= height_m:
        fail(
            key("terrain_amplitude_m"),
            f"below the robot's height ({height_m:g} m, robot.nominal_height_m)",
            p.terrain_amplitude_m,
        )
    positive(key("terrain_feature_m"), p.terrain_feature_m)
    if not (math.isfinite(p.slope_deg) and abs(p.slope_deg) < MAX_SLOPE_DEG):
        fail(key("slope_deg"), f"between -{MAX_SLOPE_DEG:g} and {MAX_SLOPE_DEG:g} degrees", p.slope_deg)


def ranges(p: PerturbConfig) -> dict[str, Any]:
    """``perturb.randomize`` checked for form: each key a scalar key of the group with [low, high], or a vector key
    with three such ranges. Values are checked by :func:`check_perturb` at both ends."""
    names = [f.name for f in dataclasses.fields(PerturbConfig) if f.name not in NOT_RANDOMIZED]
    out = {}
    for name, value in p.randomize.items():
        key = f"perturb.randomize.{name}"
        if name not in names:
            raise ConfigError(f"{key} is not a key that can be randomised (keys: {', '.join(names)})")

        def pair(v: Any, where: str = key) -> tuple[float, float]:
            ok = isinstance(v, (list, tuple)) and len(v) == 2
            ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)
            if not ok or v[0] > v[1]:
                fail(where, "a range [low, high] of two finite numbers, low <= high", v)
            return float(v[0]), float(v[1])

        if name in VECTORS:
            if not (isinstance(value, (list, tuple)) and len(value) == 3):
                fail(key, "three ranges [[low, high], [low, high], [low, high]] (forward, left, up)", value)
            out[name] = tuple(pair(v, f"{key}[{i}]") for i, v in enumerate(value))
        else:
            out[name] = pair(value)
    return out


def check_perturb(p: PerturbConfig, robot: RobotConfig, sim: SimConfig, trial: TrialConfig) -> PerturbSpec:
    """Range checks of the ``perturb`` group and of both ends of each randomised range; ConfigError naming the key."""
    height = robot.nominal_height_m
    t = _Trial(sim.dt, sim.dt * sim.control_every, height, trial.duration_s)
    drawn = ranges(p)
    if (p.max_speed_rad_s is not None or "max_speed_rad_s" in drawn) and robot.motor.law != "position":
        key = "perturb.randomize.max_speed_rad_s" if "max_speed_rad_s" in drawn else "perturb.max_speed_rad_s"
        fail(
            key,
            f"null: the servo's speed limit applies to motor law position, robot.motor.law is {robot.motor.law}",
            p.max_speed_rad_s if "max_speed_rad_s" not in drawn else list(drawn["max_speed_rad_s"]),
        )
    _check_values(p, "perturb", t)
    for end in (0, 1):
        values = {k: [r[end] for r in v] if k in VECTORS else v[end] for k, v in drawn.items()}
        _check_values(dataclasses.replace(p, **values), "perturb.randomize", t, whole_latency=False)
    _check_events(p, drawn, t)
    return PerturbSpec(p, sim.dt, trial.duration_s, height)


def floor_grid(feature: float, body_length_m: float, duration_s: float, key: str = "perturb.terrain_feature_m"):
    """(cell m, x0, x1, half width m, nx, ny) of the terrain's heightfield; ConfigError naming ``key`` if it would
    hold more than MAX_TERRAIN_VERTICES vertices."""
    cell = feature / CELLS_PER_FEATURE
    reach = TERRAIN_REACH_BL_PER_S * duration_s * body_length_m + 2 * body_length_m
    x0, x1, half = -2 * body_length_m, reach, max(TERRAIN_SIDE * reach, 4 * body_length_m)
    nx, ny = int(math.ceil((x1 - x0) / cell)) + 1, int(math.ceil(2 * half / cell)) + 1
    if nx * ny > MAX_TERRAIN_VERTICES:
        raise ConfigError(
            f"{key} must be at least {feature * math.sqrt(nx * ny / MAX_TERRAIN_VERTICES):.3g} m "
            f"for a {x1 - x0:.3g} x {2 * half:.3g} m floor ({nx * ny} vertices, at most {MAX_TERRAIN_VERTICES}), "
            f"got {feature!r}"
        )
    return cell, x0, x1, half, nx, ny


def check_terrain(spec: PerturbSpec, body_length_m: float) -> None:
    """Before the first trial: the finest floor a trial of ``spec`` can draw fits in MAX_TERRAIN_VERTICES (the
    body length is the world's, measured from the model); ConfigError naming the key otherwise."""
    c, drawn = spec.config, ranges(spec.config)
    amp_high = drawn["terrain_amplitude_m"][1] if "terrain_amplitude_m" in drawn else c.terrain_amplitude_m
    if amp_high <= 0:
        return
    if "terrain_feature_m" in drawn:
        finest = drawn["terrain_feature_m"][0]
        floor_grid(finest, body_length_m, spec.duration_s, "perturb.randomize.terrain_feature_m")
    else:
        floor_grid(c.terrain_feature_m, body_length_m, spec.duration_s)
