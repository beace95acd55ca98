"""Robot descriptions as pure data: the conversion from the mapping's joint angles to a model's joint angles.

The controllers (``sweep.trial.controllers``) and the replay on the real robot (``bittle``) both convert through here,
so the angles a robot is sent are the angles its simulated twin was given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpg import LEGS
from sweep.config.schema import RobotConfig


@dataclass(frozen=True)
class JointConversion:
    """model = sign * mapping + offset, per leg, for hips and knees (rad); arrays of shape (4,) in leg order."""

    hip_sign: np.ndarray
    hip_offset: np.ndarray
    knee_sign: np.ndarray
    knee_offset: np.ndarray

    @classmethod
    def of(cls, robot: RobotConfig) -> JointConversion:
        legs = robot.legs
        return cls(
            hip_sign=np.array([legs[leg].hip_sign for leg in LEGS], dtype=float),
            hip_offset=np.array([legs[leg].hip_offset for leg in LEGS], dtype=float),
            knee_sign=np.array([legs[leg].knee_sign for leg in LEGS], dtype=float),
            knee_offset=np.array([legs[leg].knee_offset for leg in LEGS], dtype=float),
        )

    def model_angles(self, hip: np.ndarray, knee: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Model (URDF) hip and knee angles, rad, from mapping-space angles; any leading shape, legs last."""
        return self.hip_sign * hip + self.hip_offset, self.knee_sign * knee + self.knee_offset
