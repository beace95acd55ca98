"""The real robot's joints as numbers, and the explicit motor law: pure numpy, no engine.

An envelope (``robot.envelope``) gives each joint group (abduction, hip, knee) a peak torque at standstill, a no-load
speed and a torque-speed line between them: the torque a motor can deliver while turning at speed w in the direction
of its torque is the peak up to the corner speed, then falls linearly to 0 at the no-load speed. Braking (torque
against the motion) is allowed up to the peak. :class:`Envelope` holds it per driven joint;
:class:`sweep.trial.pd.PdLaw` is the ``law: pd`` motor model (compiled, so only the trial's worker loads it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sweep.config.errors import ConfigError
from sweep.config.schema import MOTOR_LAWS, EnvelopeConfig, JointEnvelope, PdConfig

GROUPS = ("abduction", "hip", "knee")
"""The joint groups an envelope and the PD gains are given for."""
PD_STABILITY_MARGIN = 0.5
"""A PD step is accepted up to this share of the largest stable step (:func:`pd_max_dt`): at the bound itself the
joint rings without decaying."""
AT_LIMIT = 0.99
"""A sample is at a limit (friction cone) at this share of it or more: the solver reaches it only to a tolerance."""


@dataclass(frozen=True)
class Envelope:
    """Per driven joint: peak torque (N*m), no-load speed and corner speed (rad/s), range (rad)."""

    peak: np.ndarray
    no_load: np.ndarray
    corner: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def available(self, omega: np.ndarray, sign: np.ndarray) -> np.ndarray:
        """N*m a joint can deliver with torque of ``sign`` (+1/-1) while turning at ``omega`` (rad/s): the line
        for motoring (sign and omega alike), the peak for braking."""
        w = np.maximum(omega * sign, 0.0)  # speed in the direction of the torque
        fall = (self.no_load - w) / (self.no_load - self.corner)
        return self.peak * np.clip(fall, 0.0, 1.0)

    def clip(self, tau: np.ndarray, omega: np.ndarray, scale: np.ndarray | float = 1.0) -> np.ndarray:
        """``tau`` (N*m) limited to the torque-speed line at ``omega`` (rad/s), the line scaled by ``scale``."""
        sign = np.where(tau >= 0.0, 1.0, -1.0)
        return sign * np.minimum(np.abs(tau), self.available(omega, sign) * scale)

    def outside(self, tau: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Bool, same shape: a sample (N*m, rad/s) above the torque-speed line or faster than the no-load speed."""
        sign = np.where(tau >= 0.0, 1.0, -1.0)
        over = np.abs(tau) > self.available(omega, sign) * (1.0 + 1e-9) + 1e-12
        return over | (np.abs(omega) > self.no_load)

    def out_of_range(self, q: np.ndarray) -> np.ndarray:
        """Bool, same shape: an angle (rad) outside the joint's range."""
        return (q < self.low) | (q > self.high)


def group_of_driven(n_hips: int, n_knees: int, n_fixed: int) -> list[str]:
    """The group of each driven joint, in the world's order: hips, knees, then the held (abduction) joints."""
    return ["hip"] * n_hips + ["knee"] * n_knees + ["abduction"] * n_fixed


def envelope_of(env: EnvelopeConfig, groups: list[str]) -> Envelope:
    """The envelope of each driven joint (its group's); ConfigError if a group that drives a joint is null."""
    rows = []
    for g in groups:
        e: JointEnvelope | None = getattr(env, g)
        if e is None:
            raise ConfigError(f"robot.envelope.{g} must describe the {g} joints this robot drives, got null")
        rows.append((e.peak_torque_nm, e.no_load_speed_rad_s, e.corner_speed_rad_s, *e.range_rad))
    a = np.array(rows, dtype=float).reshape(len(groups), 5)
    return Envelope(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4])


def check_envelope(env: EnvelopeConfig) -> None:
    """Every number of every group given and positive, the line falling, the range ordered (ConfigError naming the
    key and the limit otherwise)."""
    for g in GROUPS:
        e = getattr(env, g)
        if e is None:
            continue
        key = f"robot.envelope.{g}"
        for name in ("peak_torque_nm", "no_load_speed_rad_s"):
            v = getattr(e, name)
            if not (_real(v) and v > 0):
                raise ConfigError(f"{key}.{name} must be a number > 0, got {v!r}")
        c = e.corner_speed_rad_s
        if not (_real(c) and 0 <= c < e.no_load_speed_rad_s):
            raise ConfigError(
                f"{key}.corner_speed_rad_s must be >= 0 and below no_load_speed_rad_s ({e.no_load_speed_rad_s!r}) "
                f"so that the torque-speed line falls to 0 there, got {c!r}"
            )
        r = e.range_rad
        if len(r) != 2 or not all(_real(v) for v in r) or not r[0] < r[1]:
            raise ConfigError(f"{key}.range_rad must be [low, high] rad with low < high, got {list(r)!r}")


def check_gains(pd: PdConfig) -> None:
    """Gains finite and >= 0, kp > 0, the lag >= 0 (ConfigError naming the key)."""
    for kind in ("kp", "kd"):
        for g in GROUPS:
            v = getattr(getattr(pd, kind), g)
            if not (_real(v) and (v > 0 if kind == "kp" else v >= 0)):
                need = "> 0" if kind == "kp" else ">= 0"
                raise ConfigError(f"robot.motor.pd.{kind}.{g} must be a number {need}, got {v!r}")
    if not (_real(pd.torque_lag_s) and pd.torque_lag_s >= 0):
        raise ConfigError(f"robot.motor.pd.torque_lag_s must be a number of s >= 0, got {pd.torque_lag_s!r}")


def pd_max_dt(kp: float, kd: float, inertia: float) -> float:
    """s, the largest physics step at which an explicit PD (gains N*m/rad, N*m*s/rad) on a joint of effective
    inertia ``inertia`` (kg*m^2) decays, under the engine's semi-implicit Euler: ``kp dt^2 + 2 kd dt < 4 I``."""
    return (math.sqrt(kd * kd + 4.0 * kp * inertia) - kd) / kp


def check_pd_step(pd: PdConfig, dt: float, inertia: dict[str, float]) -> None:
    """ConfigError if ``dt`` (s, sim.dt) is above :data:`PD_STABILITY_MARGIN` of :func:`pd_max_dt` for a group's
    gains and the smallest effective inertia (kg*m^2) of its joints, naming the gains, the step and the bound."""
    for g, i in inertia.items():
        kp, kd = getattr(pd.kp, g), getattr(pd.kd, g)
        bound = PD_STABILITY_MARGIN * pd_max_dt(kp, kd, i)
        if dt > bound:
            raise ConfigError(
                f"sim.dt must be <= {bound:.6g} s for robot.motor.pd.kp.{g}={kp!r}, kd.{g}={kd!r} on a joint of "
                f"effective inertia {i:.4g} kg*m^2 (half the step at which the PD diverges), got {dt!r}"
            )


def _real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_motor(robot) -> None:
    """The motor model is one the robot defines, its law known, its gains and the envelope valid (ConfigError
    naming the key and the limit)."""
    m = robot.motor
    if m.name not in robot.motors:
        raise ConfigError(
            f"robot.motor must be one of the motor models robot {robot.name!r} defines ({', '.join(robot.motors)}: "
            f"robot/motor=<name>), got {m.name!r}"
        )
    if m.law not in MOTOR_LAWS:
        raise ConfigError(f"robot.motor.law must be one of {', '.join(MOTOR_LAWS)}, got {m.law!r}")
    if (m.law == "pd") != (m.pd is not None):
        raise ConfigError(f"robot.motor.pd must be given with law pd and null otherwise, got {m.pd!r} (law {m.law})")
    if m.pd is not None:
        check_gains(m.pd)
    check_envelope(robot.envelope)
    for key in ("envelope_exceeded_max", "range_exceeded_max", "friction_cone_max", "flight_max"):
        v = getattr(robot.feasibility, key)
        if v is not None and not (_real(v) and 0 <= v <= 1):
            raise ConfigError(f"robot.feasibility.{key} must be null or a share within 0..1, got {v!r}")
