"""Fall detection (paper, section II): one explicit check of the base state against configured limits."""

from __future__ import annotations

from dataclasses import dataclass

FALL_CAUSES = ("body_contact", "roll", "pitch", "height")
"""Checked in this order; the first that holds is the recorded cause."""


@dataclass(frozen=True)
class FallLimits:
    h_min_m: float  # base height below this is a fall, m
    roll_max_rad: float
    pitch_max_rad: float
    body_contact: bool  # whether a body link touching the ground counts


def fall_cause(z: float, roll: float, pitch: float, body_touching: bool, limits: FallLimits) -> str | None:
    """The cause of a fall in this state (one of FALL_CAUSES), or None while the robot is up."""
    if limits.body_contact and body_touching:
        return "body_contact"
    if abs(roll) > limits.roll_max_rad:
        return "roll"
    if abs(pitch) > limits.pitch_max_rad:
        return "pitch"
    if z < limits.h_min_m:
        return "height"
    return None
