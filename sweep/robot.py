"""Robot descriptions as pure data: the conversion from the mapping's joint angles to a model's joint angles.

The simulator (``sweep.sim``) and the replay on the real robot (``bittle``) both convert through here, so the
angles a robot is sent are the angles its simulated twin was given.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pybullet_data

from cpg import LEGS

from .config import ConfigError, RobotConfig

PROJECT_ROBOTS = Path(__file__).resolve().parent / "robots"
"""URDF models shipped with the project (``urdf_root: project``)."""


def resolve_urdf(robot: RobotConfig) -> Path:
    """Absolute path of the robot's URDF; ConfigError naming ``robot.urdf`` if it does not exist."""
    roots = {"pybullet_data": Path(pybullet_data.getDataPath()), "project": PROJECT_ROBOTS}
    root = roots.get(robot.urdf_root, Path(robot.urdf_root))
    path = (root / robot.urdf).resolve()
    if not path.is_file():
        raise ConfigError(f"robot.urdf must name an existing URDF file, got {robot.urdf!r} (looked for {path})")
    return path


@functools.cache
def _file_digest(path: Path, size: int, mtime_ns: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def model_fingerprint(robot: RobotConfig) -> str:
    """What a trial's result depends on beyond its config: the URDF's bytes and the PyBullet release.

    Part of every trial key, so that a resumed run never mixes results of two models or two engines.
    """
    path = resolve_urdf(robot)
    stat = path.stat()
    try:
        engine = version("pybullet")
    except PackageNotFoundError:  # pragma: no cover - pybullet built from source
        engine = "unknown"
    return f"{_file_digest(path, stat.st_size, stat.st_mtime_ns)}/pybullet-{engine}"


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


def quantize(angles: np.ndarray, resolution_rad: float) -> np.ndarray:
    """Angles rounded to multiples of ``resolution_rad`` (a servo that takes whole degrees); unchanged if 0."""
    if resolution_rad <= 0:
        return angles
    return np.round(angles / resolution_rad) * resolution_rad
