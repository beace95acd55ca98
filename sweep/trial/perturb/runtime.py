"""The perturbations of one trial at run time: the per-trial changes of a world, and its events (pushes).

Built from a checked :class:`sweep.trial.perturb.checks.PerturbSpec`; all randomness comes from the trial's seed.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sweep.config.schema import PerturbConfig
from sweep.trial.model import Heightfield, Physics
from sweep.trial.perturb.checks import VECTORS, PerturbSpec, floor_grid, ranges

Event = Callable[[Any], None]
"""Something done to a world at a time: called with the :class:`sweep.trial.world.World`."""
PERTURB_STREAM = 0x9E3779B9
"""Second word of the perturbations' random generator seed, so their draws never alias the controller's."""
TERRAIN_STREAM = 1
"""Third word of the terrain's generator seed: the floor of a seed does not depend on what else is drawn."""
START_PAD_BL = 1.0
"""The floor is flat within this many body lengths of the spawn point, blending into the terrain over as much again,
so that every robot spawns and settles as on the plane."""
BOX_COVER = 0.3
"""Share of the floor that boxes cover."""


def body_to_world(v_body: np.ndarray, yaw: float) -> np.ndarray:
    """A body-frame vector [forward, left, up] in the world frame, for a base with heading ``yaw`` (rad).

    Pushes are defined in the heading frame (roll and pitch ignored), so "sideways" stays horizontal.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v_body[0] - s * v_body[1], s * v_body[0] + c * v_body[1], v_body[2]])


@dataclass
class Push:
    """A velocity change ``dv`` (m/s, body frame) of the whole robot at ``at_s``: impulse mass x dv on the base."""

    at_s: float
    dv: np.ndarray

    def __call__(self, world) -> None:
        _, rpy, _, _ = world.sense()
        world.push(world.mass_kg * body_to_world(self.dv, rpy[2]))


class PerturbedActuator:
    """The world's actuator behind extra command latency (whole physics steps), scaled torque limits and another
    speed limit (rad/s; None: the actuator's own).

    Commands wait ``delay_steps`` here, then enter the actuator (which adds its own latency); everything else is the
    actuator's own.
    """

    def __init__(self, inner, delay_steps: int, strength: float, max_speed_rad_s: float | None = None) -> None:
        self.inner = inner
        self.delay_steps = delay_steps
        self.forces = [f * strength for f in inner.forces]
        self.max_speed_rad_s = inner.max_speed_rad_s if max_speed_rad_s is None else max_speed_rad_s
        self._queue: deque = deque()

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def reset(self, targets: np.ndarray, tag: Any = None) -> None:
        self._queue.clear()
        self.inner.reset(targets, tag)

    def command(self, targets: np.ndarray, step: int, tag: Any = None) -> None:
        if self.delay_steps:
            self._queue.append((step + self.delay_steps, targets, tag))
        else:
            self.inner.command(targets, step, tag)

    def due(self, step: int) -> np.ndarray | None:
        while self._queue and self._queue[0][0] <= step:
            at, q, tag = self._queue.popleft()
            self.inner.command(q, at, tag)
        return self.inner.due(step)


def draw(ranges: dict[str, Any], rng: np.random.Generator, dt: float) -> dict[str, Any]:
    """One value per randomised key, uniform in its range, in key order; latency rounded to whole physics steps."""
    out: dict[str, Any] = {}
    for name in sorted(ranges):
        r = ranges[name]
        if name in VECTORS:
            out[name] = [float(lo + (hi - lo) * rng.random()) for lo, hi in r]
        else:
            lo, hi = r
            out[name] = float(lo + (hi - lo) * rng.random())
    if "latency_s" in out:
        out["latency_s"] = round(out["latency_s"] / dt) * dt
    return out


def terrain(p: PerturbConfig, rng: np.random.Generator, body_length_m: float, duration_s: float):
    """The seeded floor of ``p`` for a robot of this length: (heights (nx, ny) m, cell m, x0, y0), or None if flat.

    The field (:func:`~sweep.trial.perturb.checks.floor_grid`) spans from 2 body lengths behind the spawn point to
    as far as ``TERRAIN_REACH_BL_PER_S`` goes in the trial, ``TERRAIN_SIDE`` of that to each side; flat within
    :data:`START_PAD_BL` of the spawn point.
    ``bumps``: Gaussian-smoothed noise (correlation length ``terrain_feature_m``) scaled to +-amplitude; ``boxes``:
    squares of side 0.5-1 x feature, covering :data:`BOX_COVER` of the floor, each of a height uniform up to the
    amplitude (overlaps take the higher).
    """
    amp, feature = p.terrain_amplitude_m, p.terrain_feature_m
    if amp <= 0:
        return None
    cell, x0, x1, half, nx, ny = floor_grid(feature, body_length_m, duration_s)
    y0 = -half
    x = x0 + cell * np.arange(nx)
    y = y0 + cell * np.arange(ny)
    r = np.hypot(x[:, None], y[None, :]) / body_length_m
    if p.terrain == "bumps":
        sigma = feature / (2 * cell)  # cells; the feature is about two standard deviations of the kernel
        k = np.arange(-math.ceil(3 * sigma), math.ceil(3 * sigma) + 1)
        kernel = np.exp(-0.5 * (k / sigma) ** 2)
        h = rng.standard_normal((nx + 2 * len(k), ny + 2 * len(k)))
        h = np.apply_along_axis(np.convolve, 0, h, kernel, mode="same")
        h = np.apply_along_axis(np.convolve, 1, h, kernel, mode="same")[len(k) : -len(k), len(k) : -len(k)]
        h *= amp / np.abs(h).max()
        blend = np.clip((r - START_PAD_BL) / START_PAD_BL, 0.0, 1.0)
        h *= blend * blend * (3 - 2 * blend)  # smoothstep: flat pad, then the bumps
    else:
        h = np.zeros((nx, ny))
        n = int(BOX_COVER * (x1 - x0) * 2 * half / (0.5625 * feature**2))  # mean box area (0.75 feature)^2
        cx, cy = rng.uniform(x0, x1, n), rng.uniform(-half, half, n)
        sx, sy = rng.uniform(0.5, 1.0, (2, n)) * feature
        hz = rng.uniform(0.0, 1.0, n) * amp
        for i in range(n):
            ia, ib = np.searchsorted(x, [cx[i] - sx[i] / 2, cx[i] + sx[i] / 2])
            ja, jb = np.searchsorted(y, [cy[i] - sy[i] / 2, cy[i] + sy[i] / 2])
            h[ia:ib, ja:jb] = np.maximum(h[ia:ib, ja:jb], hz[i])
        h[r < 1.5 * START_PAD_BL] = 0.0
    return h, cell, x0, y0


class Perturbations:
    """The perturbations of one trial: per-trial changes at setup, then events in time order."""

    def __init__(self, spec: PerturbSpec, seed: int) -> None:
        self.spec = spec
        self.seed = int(seed)
        rng = np.random.default_rng([self.seed, PERTURB_STREAM])
        self.drawn = draw(ranges(spec.config), rng, spec.dt) if spec.config.randomize else {}
        self.config = c = dataclasses.replace(spec.config, **self.drawn)
        self.events: list[tuple[float, Event]] = []
        dv = np.asarray(c.push_dv, dtype=float)
        if np.any(dv != 0) and c.push_at_s < spec.duration_s:  # a push drawn past the run never happens
            t = c.push_at_s
            while True:
                self.events.append((t, Push(t, dv)))
                if c.push_every_s is None or t + c.push_every_s >= spec.duration_s:
                    break
                t += c.push_every_s
        self.events.sort(key=lambda e: e[0])
        self._next = 0

    def setup(self, world) -> dict[str, object]:
        """Set every per-trial change on a freshly reset world (nominal values where unperturbed); return the row's
        columns that say what the trial was: its mass (payload included), the push's impulse, the drawn values."""

        c, spec = self.config, self.spec
        field = None
        made = terrain(
            c, np.random.default_rng([self.seed, PERTURB_STREAM, TERRAIN_STREAM]), world.body_length_m, spec.duration_s
        )
        if made is not None:
            h, cell, x0, y0 = made
            key = json.dumps(
                [c.terrain, c.terrain_amplitude_m, c.terrain_feature_m, self.seed, world.body_length_m, spec.duration_s]
            )
            field = Heightfield(h, cell, x0, y0, key)
        world.set_model(tuple(c.com_offset_m), field)
        added = c.added_mass_kg + c.added_mass_frac * world.nominal_mass_kg
        friction = world.sim_cfg.ground_friction if c.ground_friction is None else c.ground_friction
        world.set_physics(Physics(friction, c.restitution, c.mass_scale, added, math.radians(c.slope_deg)))
        actuator = getattr(world.actuator, "inner", world.actuator)
        delay = round(c.latency_s / spec.dt)
        if delay or c.motor_strength != 1.0 or c.max_speed_rad_s is not None:
            actuator = PerturbedActuator(actuator, delay, c.motor_strength, c.max_speed_rad_s)
        world.actuator = actuator
        dv = float(np.linalg.norm(c.push_dv))
        return {
            "mass_kg": world.mass_kg,
            "push_impulse_n_s": world.mass_kg * dv if self.events else 0.0,
            "randomized": json.dumps(self.drawn, sort_keys=True) if self.drawn else "",
        }

    def due(self, t_s: float) -> list[Event]:
        """The events whose time (s after the controller started) is at or before ``t_s``, each once."""
        out = []
        while self._next < len(self.events) and self.events[self._next][0] <= t_s + 1e-12:
            out.append(self.events[self._next][1])
            self._next += 1
        return out
