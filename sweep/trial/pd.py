"""The ``law: pd`` motor model: a PD torque from the target every physics step, clipped to the envelope's
torque-speed line (:class:`sweep.trial.motor.Envelope`), optionally lagged; its kernels compiled with numba, which
only the process that steps the physics loads (the sweep's own process plans and checks without it).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sweep.config.schema import PdConfig
from sweep.trial.motor import Envelope


@numba.njit(cache=True, error_model="numpy")
def _pd_torque(target, qv, law, last, alpha):  # pragma: no cover - compiled
    """:meth:`PdLaw.torque_of_states` over the joints in one compiled loop (numpy on 12-element arrays costs more
    than the step's other work): the same line as :meth:`Envelope.clip`."""
    out = np.empty(target.shape[0])
    for i in range(target.shape[0]):
        q, qd = qv[2 * i], qv[2 * i + 1]
        want = law[0, i] * (target[i] - q) - law[1, i] * qd
        w = qd if want >= 0.0 else -qd  # speed in the direction of the torque
        w = w if w > 0.0 else 0.0
        avail = law[2, i] * min(1.0, max(0.0, (law[3, i] - w) / law[4, i]))
        clipped = min(abs(want), avail)
        want = clipped if want >= 0.0 else -clipped
        out[i] = want if alpha == 1.0 else last[i] + alpha * (want - last[i])
    return out


@numba.njit(cache=True, error_model="numpy")
def positive_power(tau, qv):  # pragma: no cover - compiled
    """W, ``sum |tau_i * qdot_i|`` of the joints, speeds from (angle, speed) pairs interleaved, summed in the
    order numpy's ``np.abs(tau * qdot).sum()`` does (eight partial sums, then the rest), to the last bit."""
    n = tau.shape[0]
    if n < 8:
        total = 0.0
        for i in range(n):
            total += abs(tau[i] * qv[2 * i + 1])
        return total
    r = np.empty(8)
    for j in range(8):
        r[j] = abs(tau[j] * qv[2 * j + 1])
    i = 8
    while i < n - n % 8:
        for j in range(8):
            r[j] += abs(tau[i + j] * qv[2 * (i + j) + 1])
        i += 8
    total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        total += abs(tau[i] * qv[2 * i + 1])
        i += 1
    return total


class PdLaw:
    """The ``pd`` motor model of the driven joints: ``tau = kp (q* - q) - kd qdot``, clipped to the envelope's
    torque-speed line (scaled by a motor strength), then a first-order lag of ``torque_lag_s`` if it is > 0."""

    def __init__(self, pd: PdConfig, groups: list[str], envelope: Envelope, dt: float) -> None:
        self.kp = np.array([getattr(pd.kp, g) for g in groups], dtype=float)
        self.kd = np.array([getattr(pd.kd, g) for g in groups], dtype=float)
        self.envelope = envelope
        self.alpha = 1.0 if pd.torque_lag_s <= 0 else 1.0 - math.exp(-dt / pd.torque_lag_s)
        self.scale = np.ones(len(groups))
        self.tau = np.zeros(len(groups))  # N*m, the torque applied in the last step

    @property
    def scale(self) -> np.ndarray:
        """The envelope's torques times this, per joint (``perturb.motor_strength``)."""
        return self._scale

    @scale.setter
    def scale(self, value: np.ndarray) -> None:
        e = self.envelope
        self._scale = value
        # the kernel's constants in one array, rows: kp, kd, peak x scale, no-load speed, no-load - corner speed
        self._law = np.ascontiguousarray(
            np.vstack((self.kp, self.kd, e.peak * value, e.no_load, e.no_load - e.corner)), dtype=float
        )

    def reset(self) -> None:
        self.tau = np.zeros_like(self.tau)

    power = staticmethod(positive_power)  # W of (torques, interleaved angle and speed pairs): compiled, for the step

    def torque(self, target: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """N*m for the next step from the target and the joints' angle (rad) and speed (rad/s) now."""
        return self.torque_of_states(target, np.ravel(np.column_stack((q, qd))))

    def torque_of_states(self, target: np.ndarray, qv: np.ndarray) -> np.ndarray:
        """:meth:`torque` from the joints' (angle rad, speed rad/s) pairs, interleaved as the engine reports them."""
        self.tau = _pd_torque(target, qv, self._law, self.tau, self.alpha)
        return self.tau
