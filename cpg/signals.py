"""Measuring rhythm from sampled signals: crossing times, period, duty, phase lags between legs.

Used on oscillator states (tests, the docs' tables) and on foot contacts (trial metrics). Pure numpy.
"""

from __future__ import annotations

import numpy as np


def upward_crossings(signal: np.ndarray, t: np.ndarray, level: float = 0.0) -> np.ndarray:
    """Times (s) at which ``signal`` crosses ``level`` upwards, linearly interpolated between samples."""
    s = np.asarray(signal, dtype=float) - level
    t = np.asarray(t, dtype=float)
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    frac = -s[idx] / (s[idx + 1] - s[idx])
    return t[idx] + frac * (t[idx + 1] - t[idx])


def periods(crossings: np.ndarray) -> np.ndarray:
    """Successive cycle durations (s) from a sorted array of crossing times."""
    return np.diff(np.asarray(crossings, dtype=float))


def phase_lags(events: list[np.ndarray], period: float, ref: int = 0) -> np.ndarray:
    """Phase of each signal's events against signal ``ref``, in cycles in [0, 1).

    ``events[i]`` holds the event times of signal i (e.g. upward crossings or touchdowns). Each event of
    signal i is compared with the latest preceding event of ``ref``; the lag is the circular mean over events,
    so jitter around 0 or 1 does not average to 0.5. NaN where a signal has no events after the first
    reference event.
    """
    ref_ev = np.asarray(events[ref], dtype=float)
    out = np.full(len(events), np.nan)
    if ref_ev.size == 0 or not np.isfinite(period) or period <= 0:
        return out
    for i, ev in enumerate(events):
        ev = np.asarray(ev, dtype=float)
        ev = ev[ev >= ref_ev[0]]
        if ev.size == 0:
            continue
        prev = ref_ev[np.searchsorted(ref_ev, ev, side="right") - 1]
        angle = 2 * np.pi * (ev - prev) / period
        mean = np.angle(np.mean(np.exp(1j * angle)))
        out[i] = (mean / (2 * np.pi)) % 1.0
    out[ref] = 0.0
    return out


def circular_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between phases a and b (cycles) on the unit circle, in [0, 0.5]."""
    d = (np.asarray(a, dtype=float) - np.asarray(b, dtype=float)) % 1.0
    return np.minimum(d, 1.0 - d)


def rhythm(xs: np.ndarray, ys: np.ndarray, dt: float, skip_s: float = 0.0) -> dict[str, object]:
    """Rhythm of a rollout (arrays of shape (steps + 1, 4), sampled every ``dt`` s), ignoring the first ``skip_s``.

    Returns ``period_s`` (mean over cycles of leg 0), ``period_spread`` (max relative deviation of a cycle
    from the mean), ``lags`` (phase of each leg against leg 0 from upward y crossings, cycles),
    ``radius_mean`` (mean of r = sqrt(x^2 + y^2) over legs and samples) and ``y_positive_share`` per leg.
    """
    t = np.arange(len(ys)) * dt
    keep = t >= skip_s
    t, xs, ys = t[keep], xs[keep], ys[keep]
    events = [upward_crossings(ys[:, i], t) for i in range(ys.shape[1])]
    cycle = periods(events[0])
    period = float(np.mean(cycle)) if cycle.size else float("nan")
    spread = float(np.max(np.abs(cycle / period - 1.0))) if cycle.size else float("nan")
    return {
        "period_s": period,
        "period_spread": spread,
        "cycles": int(cycle.size),
        "lags": phase_lags(events, period),
        "radius_mean": float(np.mean(np.hypot(xs, ys))),
        "y_positive_share": np.mean(ys > 0, axis=0),
    }
