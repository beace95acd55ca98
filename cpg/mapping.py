"""Joint mapping of the paper, equations (4)-(5), from oscillator outputs to hip and knee angles (rad)."""

from __future__ import annotations

import numpy as np

from .params import MappingParams


def joint_angles(x: np.ndarray, y: np.ndarray, mapping: MappingParams) -> tuple[np.ndarray, np.ndarray]:
    """hip = hip_base + hip_range*x; knee = knee_base - knee_range*max(0, y). Same shapes as x, y; rad.

    Negative y is cut off so the knee never extends past knee_base; it bends (decreases) only while y > 0.
    """
    hip = mapping.hip_base + mapping.hip_range * np.asarray(x, dtype=float)
    knee = mapping.knee_base - mapping.knee_range * np.maximum(0.0, np.asarray(y, dtype=float))
    return hip, knee
