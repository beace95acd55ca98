"""The gyro's balance while a skill plays: ``adjust()`` of each board (src/motion.h), pure.

Each joint gets a correction from the IMU's roll and pitch deviation from the skill's expected posture (less a
level tolerance), through the Bittle's (``>>`` leg) coefficient table, moved at most ADJUSTMENT_DAMPER_DEG per
call; on the BiBoard limited to -45..15 deg (front joints) or -45..45. Angles are firmware degrees of joints 8-15.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from opencat.boards import BIBOARD, FIRST_JOINT, NYBOARD

LEVEL_TOLERANCE_DEG = (5.0, 3.0)
"""(roll, pitch) deg within which the body counts as level: ``ROLL/PITCH_LEVEL_TOLERANCE`` (both src/motion.h)."""
ADJUSTMENT_DAMPER_DEG = 5.0
"""deg a joint's correction moves at most per ``adjust()`` call (``ADJUSTMENT_DAMPER``, both src/motion.h)."""
POSTURE_WALKING_FACTOR = 0.5
"""The roll term's factor on joints past 3 (``POSTURE_WALKING_FACTOR``): always on the BiBoard, gaits on the NyBoard."""


@dataclass(frozen=True)
class BalanceRule:
    """One board's ``adjust()``: (roll, pitch) coefficients per joint 8-15 (x pi/180 deg per IMU deg) and limits."""

    coefficients: tuple[tuple[float, float], ...]  # joints 8..15
    left_right_factor: float  # the higher side (left when roll > 0) gets this x more of the roll term
    roll_abs_from: int  # joints from this index take |roll| (the sign only picks the side)
    pitch_cutoff_deg: float | None  # gaits: the pitch deviation is clipped to +- this (BiBoard 15)
    front_max_deg: float | None  # BiBoard: front joints' correction at most this, the others 45, all >= -45
    imu_skip: int  # the correction is recomputed on frames k with k % imu_skip == 0 (``IMU_SKIP``)
    walking_factor_in_postures: bool  # the roll term's POSTURE_WALKING_FACTOR also in postures (BiBoard)


_U, _L = (50.0, 50.0), (-75.0, 37.5)
BIBOARD_BALANCE = BalanceRule(
    coefficients=(_U, _U, _U, _U, _L, _L, (_L[0], -_L[1]), (_L[0], -_L[1])),
    left_right_factor=2.0,  # LEFT_RIGHT_FACTOR 2 x |balanceSlope| 1
    roll_abs_from=8,  # `i == 1 || i > 7 ? fabs(roll) : roll`
    pitch_cutoff_deg=15.0,  # cutOff 15 for non-posture skills
    front_max_deg=15.0,  # thres = (i > 3 && i % 4 < 2) ? 15 : 45
    imu_skip=1,  # IMU_SKIP 1 (OpenCatEsp32 src/imu.h)
    walking_factor_in_postures=True,  # `(i > 3 ? POSTURE_WALKING_FACTOR : 1)`
)
"""OpenCatEsp32 src/motion.h, ``>>`` leg: uRF 50, uPF 50 (shoulders); lRF -75, +-0.5 x lPF -75 (knees)."""
_NU, _NL = (60.0, 30.0), (-90.0, 23.0)
NYBOARD_BALANCE = BalanceRule(
    coefficients=(_NU, _NU, _NU, _NU, _NL, _NL, (_NL[0], -_NL[1]), (_NL[0], -_NL[1])),
    left_right_factor=1.2,  # LEFT_RIGHT_FACTOR 1.2
    roll_abs_from=4,  # `i == 1 || i > 3`: fabs(roll) on every leg joint
    pitch_cutoff_deg=None,
    front_max_deg=None,
    imu_skip=3,  # IMU_SKIP 3 (OpenCat src/imu.h)
    walking_factor_in_postures=False,  # postureOrWalkingFactor: 1 for a posture (src/skill.h)
)
"""OpenCat src/motion.h, ``>>`` leg: uRF 60, uPF 30, lRF -90, +-0.5 x lPF -45; stored in EEPROM as
``(int8_t)round(...)`` (src/skill.h), so +-22.5 is +-23."""
BALANCE_RULES = {BIBOARD: BIBOARD_BALANCE, NYBOARD: NYBOARD_BALANCE}


def deviation(imu: tuple[float, float], expected: tuple[float, float]) -> tuple[float, float]:
    """``RollPitchDeviation`` (deg): each axis's distance from the expected posture less the level tolerance, signed
    by the reading itself (``sign(ypr) * max(|ypr - expected| - tolerance, 0)``, both boards' src/skill.h)."""
    out = []
    for value, want, tol in zip(imu, expected, LEVEL_TOLERANCE_DEG, strict=True):
        out.append(math.copysign(1.0, value) * max(abs(value - want) - tol, 0.0) if value != 0 else 0.0)
    return out[0], out[1]


def adjust(rule: BalanceRule, joint: int, dev: tuple[float, float], current: float, gait: bool = True) -> float:
    """One call of ``adjust(i)`` for firmware joint ``joint`` (8..15): the new correction (deg) from ``current``."""
    roll, pitch = dev
    c_roll, c_pitch = rule.coefficients[joint - FIRST_JOINT]
    if rule.pitch_cutoff_deg is not None:
        cutoff = rule.pitch_cutoff_deg if gait else 45.0
        pitch = max(-cutoff, min(cutoff, pitch))
    left = (joint - 1) % 4 > 1
    factor = rule.left_right_factor if (left and roll > 0) or (not left and roll < 0) else 1.0
    roll_term = (abs(roll) if joint >= rule.roll_abs_from else roll) * c_roll * factor
    walking = POSTURE_WALKING_FACTOR if (gait or rule.walking_factor_in_postures) else 1.0
    ideal = math.radians(walking * roll_term - c_pitch * pitch)
    new = current + max(-ADJUSTMENT_DAMPER_DEG, min(ADJUSTMENT_DAMPER_DEG, ideal - current))
    if rule.front_max_deg is not None:
        top = rule.front_max_deg if joint % 4 < 2 else 45.0
        new = max(-45.0, min(top, new))
    return new
