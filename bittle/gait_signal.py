"""What an IMU trace shows of a gait, and how far two traces are apart: the line at the gait's frequency (amplitude
and phase), its second harmonic, the cadence, the yaw drift and the speed, each difference over its tolerance
(:data:`TOLERANCES`). Pure numpy; :mod:`bittle.calibrate` compares a record with its simulation through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

GAIT_BAND_HZ = (0.5, 8.0)
"""Hz: where the gait's line is looked for in the IMU's spectrum."""
TOLERANCES = {
    "amp_deg": 0.3,  # deg, plus AMP_REL of the robot's amplitude
    "amp_rel": 0.05,
    "lag_s": 0.010,  # the line's phase as a time lag: the same dead time weighs alike at every gait frequency
    "cadence_rel": 0.03,
    "yaw_rate_deg_s": 3.0,
    "speed_rel": 0.06,  # plus SPEED_FLOOR_M_S
}
"""The error of each compared quantity: about the spread of one gait replayed again on the virtual Bittle (whose
board runs on the wall clock: its start and its turns vary from run to run), so a term of 1 is a difference a
second replay could show (docs/guide/robot-to-model.md has the spreads)."""
SPEED_FLOOR_M_S = 0.004


@dataclass(frozen=True)
class Features:
    """What a record (or its simulation) shows, in the units of TOLERANCES."""

    freq_hz: float  # the gait line's frequency
    pitch: complex  # deg, the pitch's complex amplitude at the gait frequency (phase from the start of motion)
    roll: complex
    pitch2: float  # deg, amplitude at twice the frequency
    roll2: float
    pitch_rms: float
    roll_rms: float
    cadence_hz: float  # the strongest line of this signal's own spectrum
    yaw_rate_deg_s: float | None
    speed_m_s: float | None


def resample(t: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``values`` (n,) at times ``t`` linearly interpolated onto ``grid`` (NaN samples dropped)."""
    ok = np.isfinite(values) & np.isfinite(t)
    return np.interp(grid, t[ok], values[ok])


def line(t: np.ndarray, x: np.ndarray, f_hz: float) -> complex:
    """Complex amplitude (deg) of ``x`` at ``f_hz`` by least squares on cos and sin, with a mean and a slope."""
    w = 2 * math.pi * f_hz
    a = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t), t - t.mean()])
    c, *_ = np.linalg.lstsq(a, x, rcond=None)
    return complex(c[0], -c[1])


def strongest_hz(t: np.ndarray, x: np.ndarray, band: tuple[float, float] = GAIT_BAND_HZ) -> float:
    """Frequency of the strongest line of ``x`` in ``band``: the periodogram's peak, refined on a fine grid."""
    dt = float(np.median(np.diff(t)))
    n = len(x)
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), 8 * n))
    f = np.fft.rfftfreq(8 * n, dt)
    inside = (f >= band[0]) & (f <= band[1])
    if not inside.any():
        return math.nan
    f0 = float(f[inside][np.argmax(spec[inside])])
    fine = np.linspace(max(band[0], f0 * 0.95), f0 * 1.05, 41)
    return float(fine[np.argmax([abs(line(t, x, fi)) for fi in fine])])


def features(
    t: np.ndarray,
    pitch: np.ndarray,
    roll: np.ndarray,
    yaw: np.ndarray | None,
    speed_m_s: float | None,
    freq_hz: float | None = None,
) -> Features:
    """The features of an IMU trace on a uniform grid ``t`` (s from the start of motion, after SKIP_S); the gait
    frequency is this trace's own strongest line unless ``freq_hz`` (the robot's) is given."""
    own = _cadence(t, pitch, roll)
    f0 = own if freq_hz is None else freq_hz
    yaw_rate = None
    if yaw is not None and np.isfinite(yaw).all():
        yaw_rate = float(np.polyfit(t, np.unwrap(np.radians(yaw)), 1)[0] * 180 / math.pi)
    return Features(
        freq_hz=f0,
        pitch=line(t, pitch, f0),
        roll=line(t, roll, f0),
        pitch2=abs(line(t, pitch, 2 * f0)),
        roll2=abs(line(t, roll, 2 * f0)),
        pitch_rms=float(np.std(pitch)),
        roll_rms=float(np.std(roll)),
        cadence_hz=own,
        yaw_rate_deg_s=yaw_rate,
        speed_m_s=speed_m_s,
    )


def _cadence(t: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> float:
    """The gait's frequency: the strongest line of whichever of pitch and roll swings more."""
    x = pitch if np.std(pitch) >= np.std(roll) else roll
    return strongest_hz(t, x)


def residual_terms(model: Features, robot: Features) -> dict[str, float]:
    """Each compared quantity's difference over its tolerance (see TOLERANCES)."""
    tol = TOLERANCES
    out: dict[str, float] = {}
    for name in ("pitch", "roll"):
        r, m = getattr(robot, name), getattr(model, name)
        scale = tol["amp_deg"] + tol["amp_rel"] * abs(r)
        out[f"{name}_amp"] = (abs(m) - abs(r)) / scale
        if abs(r) > 3 * tol["amp_deg"]:  # a phase only where there is a line to have one
            lag_s = -_wrap(np.angle(m) - np.angle(r)) / (2 * math.pi * robot.freq_hz)
            out[f"{name}_lag"] = lag_s / tol["lag_s"]
        r2, m2 = getattr(robot, f"{name}2"), getattr(model, f"{name}2")
        out[f"{name}_2f_amp"] = (m2 - r2) / (tol["amp_deg"] + tol["amp_rel"] * r2)
        rr, mr = getattr(robot, f"{name}_rms"), getattr(model, f"{name}_rms")
        out[f"{name}_rms"] = (mr - rr) / (tol["amp_deg"] + tol["amp_rel"] * rr)
    out["cadence"] = (model.cadence_hz - robot.cadence_hz) / (tol["cadence_rel"] * robot.cadence_hz)
    if robot.yaw_rate_deg_s is not None and model.yaw_rate_deg_s is not None:
        out["yaw_rate"] = (model.yaw_rate_deg_s - robot.yaw_rate_deg_s) / tol["yaw_rate_deg_s"]
    if robot.speed_m_s is not None and model.speed_m_s is not None:
        scale = tol["speed_rel"] * abs(robot.speed_m_s) + SPEED_FLOOR_M_S
        out["speed"] = (model.speed_m_s - robot.speed_m_s) / scale
    return {k: float(v) for k, v in out.items() if math.isfinite(v)}


def _wrap(a: float) -> float:
    return float((a + math.pi) % (2 * math.pi) - math.pi)


# ------------------------------------------------------------------------------------------ the robot's side
