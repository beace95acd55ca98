"""The perturbation seam: disturbances applied to a world at times of a trial, without touching the trial loop.

A :class:`Perturbations` is built from the ``perturb`` group for one trial. ``setup`` makes the per-trial physical
changes (none are configured yet; the robustness suite adds ground, body and terrain changes here); ``due`` hands
the trial loop the events whose time has come, each a function of the world. Any randomness comes from the
trial's seed through its own generator, so a trial stays a pure function of (config, seed).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .schema import PerturbConfig
from .typed import fail, positive

Event = Callable[[Any], None]
"""Something done to a world at a time: called with the :class:`sweep.sim.World`."""
PERTURB_STREAM = 0x9E3779B9
"""Second word of the perturbations' random generator seed, so their draws never alias the controller's."""


def check_perturb(p: PerturbConfig) -> PerturbConfig:
    """Range checks of the ``perturb`` group; ConfigError naming the key."""
    if len(p.push_dv) != 3:
        fail("perturb.push_dv", "a vector of 3 velocities [forward, left, up] in m/s", list(p.push_dv))
    positive("perturb.push_at_s", p.push_at_s, allow_zero=True)
    return p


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


class Perturbations:
    """The perturbations of one trial: per-trial changes at setup, then events in time order."""

    def __init__(self, config: PerturbConfig, seed: int) -> None:
        self.rng = np.random.default_rng([int(seed), PERTURB_STREAM])
        self.events: list[tuple[float, Event]] = []
        dv = np.asarray(config.push_dv, dtype=float)
        if np.any(dv != 0):
            self.events.append((config.push_at_s, Push(config.push_at_s, dv)))
        self.events.sort(key=lambda e: e[0])
        self._next = 0

    def setup(self, world) -> None:
        """Per-trial physical changes to a freshly reset world (none configured yet)."""

    def due(self, t_s: float) -> list[Event]:
        """The events whose time (s after the controller started) is at or before ``t_s``, each once."""
        out = []
        while self._next < len(self.events) and self.events[self._next][0] <= t_s + 1e-12:
            out.append(self.events[self._next][1])
            self._next += 1
        return out
