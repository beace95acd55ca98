"""The controller seam: what a controller may sense, and what it must do each control step."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

STANCE_SIGNAL = "cpg_y"
"""Key of :meth:`Controller.state` whose sign tells each leg's half of the cycle (> 0: the half the paper calls
stance); the trial pairs it with the foot contacts for ``contact_in_stance_half``. Controllers without one omit it."""


@dataclass(frozen=True)
class Sensed:
    """What the robot senses at one control step; a controller may use nothing else."""

    t_s: float  # s since the controller started
    position_m: tuple[float, float, float]  # base position, world frame
    rpy_rad: tuple[float, float, float]  # base roll, pitch, yaw
    feet: tuple[bool, ...]  # foot on the ground, legs LF, RF, LH, RH (a simulated sensor)
    joint_angles_rad: tuple[float, ...]  # measured angles of the driven joints: hips, knees (legs in order), fixed

    @classmethod
    def blind(cls, t_s: float) -> Sensed:
        """Only the clock (a replay streaming to a robot without reading it back)."""
        nan3 = (math.nan,) * 3
        return cls(t_s, nan3, nan3, (), ())


class Controller(Protocol):
    """Returns joint targets from the time and what the robot senses; reset with the trial's seed.

    ``targets`` is called once per control step with non-decreasing times (the settle phase holds t = 0) and
    returns the eight leg targets in the robot model's joint angles (rad): hips LF, RF, LH, RH, then knees.
    """

    transient_s: float  # s after the start that gait statistics skip at least (start-up of the controller)
    plays_on_board: bool = False
    """Where the gait is played: False, the host sends each control step's ``targets``; True, ``targets`` holds the
    settle posture and then ``play()`` hands the board its gait (an ``OnboardPlay``), which the board plays alone."""

    def reset(self, seed: int) -> None: ...

    def targets(self, sensed: Sensed) -> np.ndarray: ...

    def state(self) -> dict[str, np.ndarray]:
        """Named internal state after the last ``targets`` call, for recordings and metrics (copies)."""
        ...
