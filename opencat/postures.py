"""Petoi's postures for the Bittle, as the firmware ships them (NyBoard src/InstinctBittle.h, period 1 skills).

Values from OpenCat (MIT License, Copyright (c) 2022 Rongzhong Li): each posture is the 16 joint angles in degrees
(0 head pan, 1 head tilt, 2 tail, 3-7 unused on a Bittle, 8-11 shoulders LF, RF, RB, LB, 12-15 knees). The firmware
plays a posture as one eased ``transform()`` from the current angles (:mod:`opencat.motion`), shifted at random
(:func:`posture_shift`); its expected pitch (the header's third value) is what the gyro balance holds it at.
"""

from __future__ import annotations

import math

import numpy as np

from opencat.boards import N_JOINTS, NYBOARD

POSTURES: dict[str, tuple[int, ...]] = {
    "balance": (0, 0, 0, 0, 0, 0, 0, 0, 30, 30, 30, 30, 30, 30, 30, 30),
    "buttUp": (20, 40, 0, 0, 5, 5, 3, 3, 90, 90, 45, 45, -60, -60, 5, 5),
    "calib": (0,) * N_JOINTS,
    "dropped": (0, 30, 0, 0, -5, -5, 15, 15, -75, -75, 45, 45, 60, 60, -30, -30),
    "lifted": (0, -20, 0, 0, 0, 0, 0, 0, 60, 60, 75, 75, 45, 45, 75, 75),
    "lnd": (50, -20, 0, 0, 0, 0, 0, 0, 60, 60, 80, 80, -20, -20, -30, -30),
    "rest": (-30, -80, -45, 0, -3, -3, 3, 3, 75, 75, 75, 75, -55, -55, -55, -55),
    "sit": (0, 0, -45, 0, -5, -5, 20, 20, 45, 45, 105, 105, 45, 45, -45, -45),
    "str": (0, 30, 0, 0, -5, -5, 0, 0, -75, -75, 30, 30, 60, 60, 0, 0),
    "up": (0, 0, 0, 0, 0, 0, 0, 0, 30, 30, 30, 30, 30, 30, 30, 30),
    "zero": (0,) * N_JOINTS,
}
UNSHIFTED = ("calib",)
"""Postures the firmware plays without its random protective shift (``loadFrame``: every posture but ``calib``)."""


def posture(name: str) -> np.ndarray:
    """The 16 angles of a posture, deg (int); KeyError if the firmware has no posture of that name."""
    return np.array(POSTURES[name], dtype=int)


def posture_shift(board: str, rng: np.random.Generator) -> float:
    """deg added to every joint of a posture from ``k<name>`` (``protectiveShift``): on a NyBoard
    ``random() % 100 / 10.0 - 5`` (OpenCat src/skill.h ``loadFrame``), -5.0..+4.9 in tenths; on a BiBoard
    ``int8_t(esp_random() % 60 / 10.0 - 3)`` (OpenCatEsp32 src/skill.h ``loadBySkillName``), a whole -3..+2."""
    if board == NYBOARD:
        return int(rng.integers(0, 100)) / 10.0 - 5.0
    return float(math.trunc(int(rng.integers(0, 60)) / 10.0 - 3.0))
