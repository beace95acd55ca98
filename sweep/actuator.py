"""How a commanded joint target reaches a joint: the one owner of the actuator model.

A command is rounded to the servo's resolution (a Bittle takes whole degrees), held back by the command latency
(whole physics steps), then tracked by the physics engine's position servo, which this module parameterises: a
first-order lag with time constant tau, a torque limit and an optional speed limit. The engine's per-step gain is
a fraction of the error corrected per step, so a fixed gain is a different servo at another dt; here
``kp = dt / tau`` and the servo stays the same when dt changes. Pure logic: the world
(:class:`sweep.sim.World`) asks :meth:`Actuator.due` before each physics step and hands the result to the engine.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from .schema import MotorConfig


def quantize(angles: np.ndarray, resolution_rad: float) -> np.ndarray:
    """Angles rounded to multiples of ``resolution_rad`` (a servo that takes whole degrees); unchanged if 0."""
    if resolution_rad <= 0:
        return angles
    return np.round(angles / resolution_rad) * resolution_rad


def latency_steps(latency_s: float, dt: float) -> int:
    """The latency as whole physics steps (the spec checks that it is whole)."""
    return round(latency_s / dt) if latency_s > 0 else 0


class Actuator:
    """Commands in, motor targets out, one physics step at a time; each command may carry a tag (the
    controller's state when it was made), so that what the robot does is paired with the command it executes."""

    def __init__(self, motor: MotorConfig, dt: float, n_joints: int) -> None:
        self.resolution_rad = motor.resolution_rad
        self.latency_steps = latency_steps(motor.latency_s, dt)
        self.forces = [motor.force_nm] * n_joints  # N*m
        self.position_gains = [dt / motor.time_constant_s] * n_joints  # the engine's kp for time constant tau
        self.velocity_gains = [motor.velocity_gain] * n_joints
        self.max_speed_rad_s = motor.max_speed_rad_s  # None: only the torque limits the speed
        self._pending: deque[tuple[int, np.ndarray, Any]] = deque()  # (due step, target, tag)
        self._new: np.ndarray | None = None
        self.applied: np.ndarray = np.zeros(n_joints)  # the target the motors track now, rad
        self.applied_tag: Any = None

    def reset(self, targets: np.ndarray, tag: Any = None) -> None:
        """Start holding ``targets`` at once (no latency), with nothing in flight."""
        self._pending.clear()
        self._new = quantize(targets, self.resolution_rad)
        self.applied, self.applied_tag = self._new, tag

    def command(self, targets: np.ndarray, step: int, tag: Any = None) -> None:
        """A new command, given after ``step`` physics steps; it takes effect ``latency_steps`` later."""
        q = quantize(targets, self.resolution_rad)
        if self.latency_steps:
            self._pending.append((step + self.latency_steps, q, tag))
        else:
            self._new = q
            self.applied, self.applied_tag = q, tag

    def due(self, step: int) -> np.ndarray | None:
        """The new motor target to apply before physics step ``step`` (0-based count of steps taken), or None."""
        if self._pending and self._pending[0][0] <= step:
            _, q, tag = self._pending.popleft()
            self.applied, self.applied_tag = q, tag
            return q
        q, self._new = self._new, None
        return q
