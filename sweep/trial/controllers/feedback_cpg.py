"""The paper's CPG closed through the senses the robot has: foot contacts into the oscillators, heading and attitude
from the IMU into the mapping (``controller=cpg_feedback``; the paper names sensory feedback as its future work).

Equations, per leg i, on top of the paper's (1)-(5) (docs/results/closed-loop.md):

- **Contact (phase) feedback**, after Righetti & Ijspeert, "Pattern generators with sensory feedback for the
  control of quadruped locomotion", ICRA 2008: an oscillator waits at the end of a half-cycle for the event that
  should end it. Each leg's frequency is scaled by ``rate_i = 1 - contact_gain * hold_i``, where ``hold_i = 1``
  (a) at the end of the lifting half (y_i > 0, x_i < 0, y_i < contact_window * sqrt(mu)) while the foot has not
  touched down, or (b) at the end of the support half (y_i <= 0, x_i > 0, |y_i| < contact_window * sqrt(mu))
  while none of the legs it alternates with (k_ij < 0 in the gait's coupling) is on the ground; else 0.
- **Heading correction** from the IMU yaw ψ (unwrapped, against the heading at the start), with
  ``a = clip(heading_gain * (ψ - ψ0), -heading_limit, heading_limit)`` and ``heading_via``:
  ``knee_offset`` (default): each knee's mapping angle moves by ``a * left_i`` (rad): the left legs stand longer,
  the right shorter, and a robot that turned left turns back (docs/results/closed-loop.md measures how far);
  ``hip_amplitude``: the
  hip amplitude of the left legs is scaled by ``1 + a`` and of the right legs by ``1 - a`` (longer strides on the
  side that lags).
- **Attitude correction** from roll φ and pitch θ (PyBullet: θ > 0 nose down, φ > 0 right side down): each knee's
  mapping angle moves by ``+attitude_gain * (θ * front_i - φ * left_i)`` (front_i, left_i = +1 or -1): the mapping's
  knee extends the leg as it grows, so with a gain > 0 the legs on the low side straighten, with a gain < 0 they
  bend. The same form on the attitude's rates damps a roll or pitch as it starts: ``+roll_rate_gain * (-φ' * left_i)
  + pitch_rate_gain * θ' * front_i`` (s; φ', θ' in rad/s: the difference of two IMU samples over their interval),
  the legs on the side that is going down extend. The whole attitude correction is clipped to
  ``±attitude_limit`` rad a knee (the roll rate's effect on a pushed Laikago: docs/results/closed-loop.md).

The IMU is sampled at ``imu_rate_hz`` (held between samples) with Gaussian noise ``imu_noise_rad`` drawn from the
trial's seed; contacts only where the robot description has foot sensors (``robot.foot_sensors``). With all three
gains at 0 the controller is the open-loop CPG, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import MISSING

import cpg
from sweep.config.errors import ConfigError
from sweep.config.schema import RobotConfig
from sweep.config.typed import positive
from sweep.trial.controllers.base import STANCE_SIGNAL, Sensed
from sweep.trial.controllers.open_loop_cpg import CpgSpec, OpenLoopCpg, OpenLoopCpgConfig, check_cpg

LEFT = np.array([1.0, -1.0, 1.0, -1.0])
"""+1 for the left legs (LF, LH), -1 for the right (RF, RH)."""
FRONT = np.array([1.0, 1.0, -1.0, -1.0])
"""+1 for the front legs, -1 for the hind legs."""
SENSOR_STREAM = 0x5EED5
"""Second word of the sensor-noise generator's seed: noise never aliases the oscillators' initial state."""


@dataclass
class FeedbackCpgConfig:
    """``controller=cpg_feedback``: the gains (0 = off) and the sensors they read."""

    name: str = MISSING
    contact_gain: float = MISSING  # 0..1, share of an oscillator's speed removed while it waits at a transition
    contact_window: float = MISSING  # share of sqrt(mu) in |y| at the end of a half-cycle where a leg may wait
    heading_via: str = MISSING  # knee_offset | hip_amplitude: what the heading correction moves
    heading_gain: float = MISSING  # per rad of heading error: rad of knee offset, or relative hip-amplitude change
    # (signed: a robot that turns the other way for the same offset needs it negative)
    heading_limit: float = MISSING  # largest correction (0..1): rad of knee offset, or relative amplitude change
    attitude_gain: float = MISSING  # rad of knee offset per rad of roll or pitch; > 0 straightens the low side
    roll_rate_gain: float = MISSING  # s: rad of knee offset per rad/s of roll rate; > 0 extends the falling side
    pitch_rate_gain: float = MISSING  # s: rad of knee offset per rad/s of pitch rate; > 0 extends the falling end
    attitude_limit: float = MISSING  # rad: the largest attitude correction of a knee (angle and rate terms)
    imu_rate_hz: float = MISSING  # Hz, IMU attitude samples (held in between)
    imu_noise_rad: float = MISSING  # rad, standard deviation of the IMU's roll/pitch/yaw noise


HEADING_VIA = ("knee_offset", "hip_amplitude")
"""What the heading correction moves (the module's equations)."""


@dataclass(frozen=True)
class FeedbackCpgSpec:
    cpg: CpgSpec
    gains: FeedbackCpgConfig
    control_dt: float  # s


def check_feedback_cpg(
    own: FeedbackCpgConfig,
    groups: dict[str, Any],
    control_dt: float,
    like: tuple[dict[str, Any], FeedbackCpgSpec, float] | None = None,
) -> FeedbackCpgSpec:
    """The network as for ``controller=cpg`` (``like`` as there), and the feedback keys; ConfigError naming the key."""
    net_like = None if like is None else (like[0], like[1].cpg, like[2])
    net = check_cpg(OpenLoopCpgConfig(name="cpg"), groups, control_dt, net_like)
    for key in ("contact_gain", "imu_noise_rad"):
        positive(f"controller.{key}", getattr(own, key), allow_zero=True)
    for key, unit in (
        ("heading_gain", "per rad"),
        ("attitude_gain", "rad/rad"),
        ("roll_rate_gain", "s"),
        ("pitch_rate_gain", "s"),
    ):
        if not math.isfinite(getattr(own, key)):
            raise ConfigError(f"controller.{key} must be a finite number ({unit}), got {getattr(own, key)!r}")
    positive("controller.attitude_limit", own.attitude_limit)
    if own.contact_gain > 1:
        raise ConfigError(f"controller.contact_gain must be between 0 and 1 (1 holds a leg), got {own.contact_gain!r}")
    if own.heading_via not in HEADING_VIA:
        raise ConfigError(f"controller.heading_via must be one of {', '.join(HEADING_VIA)}, got {own.heading_via!r}")
    for key in ("contact_window", "heading_limit"):
        value = getattr(own, key)
        if not (math.isfinite(value) and 0 < value <= 1):
            raise ConfigError(f"controller.{key} must be in (0, 1], got {value!r}")
    positive("controller.imu_rate_hz", own.imu_rate_hz)
    if own.imu_rate_hz > 1 / control_dt + 1e-9:
        raise ConfigError(
            f"controller.imu_rate_hz must be at most the control rate {1 / control_dt:g} Hz, got {own.imu_rate_hz!r}"
        )
    if own.contact_gain > 0 and not groups["robot"].get("foot_sensors", False):
        raise ConfigError(
            f"controller.contact_gain must be 0 on robot {groups['robot'].get('name')!r}: it has no foot contact "
            f"sensors (robot.foot_sensors is false), got {own.contact_gain!r}"
        )
    return FeedbackCpgSpec(net, own, control_dt)


class FeedbackCpg(OpenLoopCpg):
    """The open-loop CPG with contact, heading and attitude feedback (see the module's equations)."""

    def __init__(self, spec: FeedbackCpgSpec, robot: RobotConfig) -> None:
        super().__init__(spec.cpg, robot)
        self.gains = spec.gains
        self.alternates = spec.cpg.coupling < 0  # (4, 4): leg j alternates with leg i
        self.window = spec.gains.contact_window * math.sqrt(spec.cpg.hopf.mu)
        self.imu_period_s = 1.0 / spec.gains.imu_rate_hz

    def reset(self, seed: int) -> None:
        super().reset(seed)
        self.rng = np.random.default_rng([int(seed), SENSOR_STREAM])
        self._imu_t = -math.inf
        self._imu = np.zeros(3)  # roll, pitch, yaw as last sampled (yaw unwrapped)
        self._imu_rate = np.zeros(3)  # rad/s, between the last two samples (0 until there are two)
        self._yaw0: float | None = None
        self.rate = np.ones(4)

    def _sample_imu(self, sensed: Sensed) -> None:
        """Roll, pitch and unwrapped yaw at the IMU's rate, with its noise, and their rates from the last two
        samples; held between samples."""
        if sensed.t_s + 1e-9 < self._imu_t + self.imu_period_s or not math.isfinite(sensed.rpy_rad[0]):
            return
        previous_t, self._imu_t = self._imu_t, sensed.t_s
        noise = self.rng.normal(0.0, self.gains.imu_noise_rad, 3) if self.gains.imu_noise_rad > 0 else np.zeros(3)
        roll, pitch, yaw = (np.asarray(sensed.rpy_rad, dtype=float) + noise).tolist()
        if self._yaw0 is None:
            self._yaw0, unwrapped = yaw, yaw
            sample = np.array([roll, pitch, unwrapped])
        else:
            unwrapped = self._imu[2] + math.remainder(yaw - self._imu[2], 2 * math.pi)
            sample = np.array([roll, pitch, unwrapped])
            self._imu_rate = (sample - self._imu) / (sensed.t_s - previous_t)
        self._imu = sample

    def _hold(self, feet: tuple[bool, ...]) -> np.ndarray:
        """Which oscillators wait at a transition for their event (contact feedback)."""
        if not feet:
            return np.zeros(4)
        on = np.asarray(feet, dtype=bool)
        x, y, w = self.x, self.y, self.window
        end_of_lift = (y > 0) & (x < 0) & (y < w) & ~on
        partner_down = (self.alternates & on[None, :]).any(axis=1)
        end_of_support = (y <= 0) & (x > 0) & (-y < w) & ~partner_down
        return (end_of_lift | end_of_support).astype(float)

    def targets(self, sensed: Sensed) -> np.ndarray:
        g = self.gains
        t = sensed.t_s
        due = round(t / self.spec.cpg_dt)
        if due > self._steps:  # the rate was set from what was sensed at the previous control step
            self.x, self.y = self.net.advance_modulated(self.x, self.y, self.spec.cpg_dt, due - self._steps, self.rate)
            self._steps = due
        if g.contact_gain > 0:
            self.rate = 1.0 - g.contact_gain * self._hold(sensed.feet)
        attitude = g.attitude_gain != 0 or g.roll_rate_gain != 0 or g.pitch_rate_gain != 0
        if g.heading_gain != 0 or attitude:
            self._sample_imu(sensed)
        ox, oy = self.net.outputs(self.x, self.y, t)
        hip, knee = cpg.joint_angles(ox, oy, self.spec.mapping)
        if g.heading_gain != 0 and self._yaw0 is not None:
            a = float(np.clip(g.heading_gain * (self._imu[2] - self._yaw0), -g.heading_limit, g.heading_limit))
            if g.heading_via == "knee_offset":
                knee = knee + a * LEFT
            else:
                hip = self.spec.mapping.hip_base + (hip - self.spec.mapping.hip_base) * (1.0 + a * LEFT)
        if attitude and self._yaw0 is not None:
            (roll, pitch, _), (roll_rate, pitch_rate, _) = self._imu, self._imu_rate
            correction = (
                g.attitude_gain * (pitch * FRONT - roll * LEFT)
                - g.roll_rate_gain * roll_rate * LEFT
                + g.pitch_rate_gain * pitch_rate * FRONT
            )
            knee = knee + np.clip(correction, -g.attitude_limit, g.attitude_limit)
        return np.concatenate(self.conversion.model_angles(hip, knee))

    def state(self) -> dict[str, np.ndarray]:
        return {"cpg_x": self.x, STANCE_SIGNAL: self.y, "cpg_rate": self.rate}
