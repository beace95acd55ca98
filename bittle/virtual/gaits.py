"""The gait skills a virtual board plays by name (``k<gait>``): its own board's shipped tables, as the sweep reads
them (:func:`sweep.trial.controllers.petoi_skill.load_skill`: OpenCat's ``InstinctBittle.h`` gaits for the NyBoard,
OpenCatEsp32's ``InstinctBittleESP.h`` for the BiBoard, with the BiBoard's aliases). How the board plays them is the
sweep's model too (:mod:`opencat.gait`, through the robot's board plant)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sweep.config.errors import ConfigError
from sweep.trial.controllers.petoi_skill import load_skill

from .rules import StoredSkill


def gait_lookup(board: str) -> Callable[[str], StoredSkill | None]:
    """``name`` -> the board's shipped gait of that name (period > 1), or None (a posture or no such skill)."""
    cache: dict[str, StoredSkill | None] = {}

    def find(name: str) -> StoredSkill | None:
        if name not in cache:
            try:
                found = load_skill(name, None, board)
            except ConfigError:
                cache[name] = None
            else:
                roll, pitch = found.expected_rp
                cache[name] = (
                    StoredSkill(name, found.period, int(roll), int(pitch), 1, np.asarray(found.frames, dtype=float))
                    if found.period > 1
                    else None
                )
        return cache[name]

    return find
