"""Gait metrics from a recorded episode: pure numpy on named arrays, SI units, one flat dict per trial."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpg import LEGS
from cpg.signals import phase_lags

MIN_AIR_SAMPLES = 2
"""A foot must be off the ground for this many samples before its next contact counts as a touchdown
(contacts chatter for a sample or two at impact)."""
MIN_COT_DISTANCE_M = 0.05
"""Cost of transport is reported only past this forward distance (it diverges as the distance goes to 0)."""

METRIC_COLUMNS = (
    "distance_m",
    "speed_mps",
    "speed_bls",
    "lateral_m",
    "yaw_rad",
    "yaw_max_rad",
    "height_rms_m",
    "roll_rms_rad",
    "roll_max_rad",
    "pitch_rms_rad",
    "pitch_max_rad",
    *(f"duty_{leg}" for leg in LEGS),
    "stride_hz",
    *(f"contact_lag_{leg}" for leg in LEGS[1:]),
    "contact_in_stance_half",
    "contact_in_swing_half",
    "cost_of_transport",
    "energy_j",
    "tracking_rms_rad",
    "walked_s",
    "slew_saturation",
    "torque_saturation",
    "frame_rate_hz",
    "frames_skipped",
)


@dataclass
class Episode:
    """Samples of the run phase of a trial, one row per control step (after the physics of that step)."""

    t: np.ndarray  # (n,) s since the controller started
    pos: np.ndarray  # (n, 3) base position, m
    rpy: np.ndarray  # (n, 3) roll, pitch, yaw, rad
    feet: np.ndarray  # (n, 4) bool, foot on the ground
    stance_signal: np.ndarray  # (n, 4) the controller's half-cycle signal (CPG: y > 0 is the half run at
    # omega_stance, where the knee lifts); NaN for a controller without one
    start_pos: np.ndarray  # (3,) base position when the controller started, m
    start_yaw: float  # rad, heading when the controller started
    energy_j: float  # mechanical work of the joints, sum |tau * omega| dt, J


def touchdowns(contact: np.ndarray, t: np.ndarray, min_air: int = MIN_AIR_SAMPLES) -> np.ndarray:
    """Times (s) at which a foot lands after at least ``min_air`` samples in the air."""
    on = np.flatnonzero(np.asarray(contact, dtype=bool))
    if on.size == 0:
        return np.zeros(0)
    air_before = np.diff(on) - 1  # samples in the air between two samples on the ground
    landings = on[1:][air_before >= min_air]
    if on[0] >= min_air:  # the first contact, after a start in the air
        landings = np.concatenate(([on[0]], landings))
    return np.asarray(t, dtype=float)[landings]


def episode_metrics(
    ep: Episode,
    nominal_height_m: float,
    body_length_m: float,
    mass_kg: float,
    gravity: float,
    skip_s: float,
) -> dict[str, float]:
    """The trial's gait metrics (see METRIC_COLUMNS); NaN where a metric is undefined (e.g. no strides).

    Duty factors, contact shares, stride and phase lags use samples from ``skip_s`` on (s since the start).
    """
    out = dict.fromkeys(METRIC_COLUMNS, math.nan)
    if len(ep.t) == 0:
        out.update(distance_m=0.0, speed_mps=0.0, speed_bls=0.0, walked_s=0.0, energy_j=ep.energy_j)
        return out
    out.update(_path_metrics(ep, nominal_height_m, body_length_m))
    distance = out["distance_m"]
    if distance >= MIN_COT_DISTANCE_M:
        out["cost_of_transport"] = float(ep.energy_j / (mass_kg * gravity * distance))
    out.update(_gait_metrics(ep, skip_s))
    return out


def _path_metrics(ep: Episode, nominal_height_m: float, body_length_m: float) -> dict[str, float]:
    """Where the base went in the frame of its start heading (m, m/s, BL/s), its heading and attitude (rad)."""
    heading = np.array([math.cos(ep.start_yaw), math.sin(ep.start_yaw)])
    normal = np.array([-heading[1], heading[0]])
    d = ep.pos[:, :2] - ep.start_pos[:2]
    forward, lateral = d @ heading, d @ normal
    # heading change since the start, unwrapped: a robot that turns a full circle has turned 2 pi, not 0
    yaw = np.unwrap(np.concatenate(([ep.start_yaw], ep.rpy[:, 2])))[1:] - ep.start_yaw
    walked = float(ep.t[-1])
    distance = float(forward[-1])
    speed = distance / walked if walked > 0 else 0.0
    return dict(
        distance_m=distance,
        speed_mps=speed,
        speed_bls=speed / body_length_m,
        lateral_m=float(lateral[-1]),
        yaw_rad=float(yaw[-1]),
        yaw_max_rad=float(np.max(np.abs(yaw))),
        height_rms_m=float(np.sqrt(np.mean((ep.pos[:, 2] - nominal_height_m) ** 2))),
        roll_rms_rad=float(np.sqrt(np.mean(ep.rpy[:, 0] ** 2))),
        roll_max_rad=float(np.max(np.abs(ep.rpy[:, 0]))),
        pitch_rms_rad=float(np.sqrt(np.mean(ep.rpy[:, 1] ** 2))),
        pitch_max_rad=float(np.max(np.abs(ep.rpy[:, 1]))),
        energy_j=float(ep.energy_j),
        walked_s=walked,
    )


def _gait_metrics(ep: Episode, skip_s: float) -> dict[str, float]:
    """Duty factors, contact shares per half-cycle, stride (Hz) and phase lags, of the samples from ``skip_s`` on.

    Skipped: the oscillators' transient, and the amplitude ramp if any. Only the defined ones are returned.
    """
    keep = ep.t >= skip_s
    if not keep.any():
        keep = np.ones(len(ep.t), dtype=bool)
    out = {f"duty_{leg}": float(np.mean(ep.feet[keep, i])) for i, leg in enumerate(LEGS)}
    # Which half of the oscillation the feet are really on the ground in (all legs pooled). Under equation (3)
    # the "stance" frequency runs while y > 0, which is also when equation (5) lifts the knee.
    signal = ep.stance_signal[keep]
    named_stance, named_swing = signal > 0, signal <= 0  # NaN (no signal) is neither
    feet = ep.feet[keep]
    if named_stance.any():
        out["contact_in_stance_half"] = float(feet[named_stance].mean())
    if named_swing.any():
        out["contact_in_swing_half"] = float(feet[named_swing].mean())
    events = [touchdowns(ep.feet[keep, i], ep.t[keep]) for i in range(len(LEGS))]
    if events[0].size >= 3:
        period = float(np.median(np.diff(events[0])))
        out["stride_hz"] = 1.0 / period
        lags = phase_lags(events, period)
        for i, leg in enumerate(LEGS[1:], start=1):
            out[f"contact_lag_{leg}"] = float(lags[i])
    return out


def actuator_metrics(
    slew_steps: list[int],
    torque_steps: list[int],
    steps: int,
    frame_steps: list[int] | None,
    skipped: int | None,
    dt: float,
) -> dict[str, float]:
    """Transferability of the run phase: how much of it the servos spent at their limits, and the firmware's pace.

    ``slew_steps`` / ``torque_steps``: per joint, the physics steps at the speed / torque limit, of ``steps``.
    ``slew_saturation`` and ``torque_saturation`` are the busiest joint's share of the time (0..1; bittlejuice:
    gaits slew-saturated more than ~15 % of the time did not transfer). ``frame_rate_hz``: frames the board took
    per second (moves started, first to last); NaN without a board or with fewer than two. ``frames_skipped``:
    frames replaced by a newer one while the board was busy (never run).
    """
    out = {"slew_saturation": math.nan, "torque_saturation": math.nan, "frame_rate_hz": math.nan}
    out["frames_skipped"] = math.nan if skipped is None else float(skipped)
    if steps > 0:
        out["slew_saturation"] = max(slew_steps, default=0) / steps
        out["torque_saturation"] = max(torque_steps, default=0) / steps
    if frame_steps is not None and len(frame_steps) > 1 and frame_steps[-1] > frame_steps[0]:
        out["frame_rate_hz"] = (len(frame_steps) - 1) / ((frame_steps[-1] - frame_steps[0]) * dt)
    return out
