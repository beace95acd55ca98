"""Petoi's postures for the Bittle, as the OpenCat firmware ships them (``src/InstinctBittle.h``, period 1 skills).

Values read from PetoiCamp/OpenCat 54da7b7 (June 2025), MIT License, Copyright (c) 2022 Rongzhong Li: each posture
is the 16 joint angles in degrees (0 head pan, 1 head tilt, 2 tail, 3-7 unused on a Bittle, 8-11 shoulders LF, RF,
RB, LB, 12-15 knees). The firmware plays a posture as one eased ``transform()`` from the current angles; its
expected pitch (the header's third value) is what the gyro balance holds it at, not used here.
"""

from __future__ import annotations

import numpy as np

POSTURES: dict[str, tuple[int, ...]] = {
    "balance": (0, 0, 0, 0, 0, 0, 0, 0, 30, 30, 30, 30, 30, 30, 30, 30),
    "buttUp": (20, 40, 0, 0, 5, 5, 3, 3, 90, 90, 45, 45, -60, -60, 5, 5),
    "calib": (0,) * 16,
    "dropped": (0, 30, 0, 0, -5, -5, 15, 15, -75, -75, 45, 45, 60, 60, -30, -30),
    "lifted": (0, -20, 0, 0, 0, 0, 0, 0, 60, 60, 75, 75, 45, 45, 75, 75),
    "lnd": (50, -20, 0, 0, 0, 0, 0, 0, 60, 60, 80, 80, -20, -20, -30, -30),
    "rest": (-30, -80, -45, 0, -3, -3, 3, 3, 75, 75, 75, 75, -55, -55, -55, -55),
    "sit": (0, 0, -45, 0, -5, -5, 20, 20, 45, 45, 105, 105, 45, 45, -45, -45),
    "str": (0, 30, 0, 0, -5, -5, 0, 0, -75, -75, 30, 30, 60, 60, 0, 0),
    "up": (0, 0, 0, 0, 0, 0, 0, 0, 30, 30, 30, 30, 30, 30, 30, 30),
    "zero": (0,) * 16,
}
UNSHIFTED = ("calib",)
"""Postures the firmware plays without its random protective shift (``loadFrame``: every posture but ``calib``)."""


def posture(name: str) -> np.ndarray:
    """The 16 angles of a posture, deg (int); KeyError if the firmware has no posture of that name."""
    return np.array(POSTURES[name], dtype=int)
