"""The robot model on disk and the plain data a world is built from, without the engine.

What a trial key needs of the model (:func:`model_fingerprint`: the URDF's bytes and the engine's release), which
worlds may be shared (:func:`world_key`), and the values a perturbation hands to a world (:class:`Physics`,
:class:`Heightfield`). Importing this module does not import the physics engine: the run layer plans and keys
trials with it, and :mod:`sweep.trial.world` builds worlds from it.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import asdict, dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pybullet_data

from sweep.config.errors import ConfigError
from sweep.config.identity import config_hash
from sweep.config.schema import RobotConfig, SimConfig

try:
    ENGINE_VERSION = f"pybullet-{version('pybullet')}"
except PackageNotFoundError:  # pragma: no cover - built from source
    ENGINE_VERSION = "pybullet-unknown"
"""The physics engine and its release, for provenance and trial keys."""
PROJECT_ROBOTS = Path(__file__).resolve().parent / "robots"
"""URDF models shipped with the project (``urdf_root: project``)."""
ENGINE_DATA = "pybullet_data"
"""``urdf_root`` naming the models that ship with the engine (the Laikago)."""


@dataclass(frozen=True)
class Heightfield:
    """A floor of heights (m) on a regular grid: ``heights[i, j]`` at x = x0 + i * cell_m, y = y0 + j * cell_m."""

    heights: np.ndarray  # (nx, ny) m
    cell_m: float
    x0: float
    y0: float
    key: str  # a digest of all of the above: worlds with equal keys have the same floor


@dataclass(frozen=True)
class Physics:
    """What a trial may change in a world without rebuilding it; :meth:`World.nominal_physics` is the unperturbed."""

    ground_friction: float  # lateral friction of the floor
    restitution: float  # restitution of robot-floor contacts (PyBullet multiplies the two bodies' values)
    mass_scale: float  # every link's mass times this (PyBullet rescales inertia from the collision shapes)
    added_mass_kg: float  # kg on the base
    slope_rad: float  # gravity tilted so that the floor rises along the spawn heading at this angle


def resolve_urdf(robot: RobotConfig) -> Path:
    """Absolute path of the robot's URDF; ConfigError naming ``robot.urdf`` if it does not exist."""
    roots = {ENGINE_DATA: Path(pybullet_data.getDataPath()), "project": PROJECT_ROBOTS}
    root = roots.get(robot.urdf_root, Path(robot.urdf_root))
    path = (root / robot.urdf).resolve()
    if not path.is_file():
        raise ConfigError(f"robot.urdf must name an existing URDF file, got {robot.urdf!r} (looked for {path})")
    return path


@functools.cache
def _file_digest(path: Path, size: int, mtime_ns: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def model_fingerprint(robot: RobotConfig) -> str:
    """What a trial's result depends on beyond its config: the URDF's bytes and the engine's release.

    Part of every trial key, so that a resumed run never mixes results of two models or two engines.
    """
    path = resolve_urdf(robot)
    stat = path.stat()
    return f"{_file_digest(path, stat.st_size, stat.st_mtime_ns)}/{ENGINE_VERSION}"


def world_key(robot: RobotConfig, sim: SimConfig) -> str:
    """Worlds are shared only between trials with the same robot and the same physics settings."""
    physics = {k: v for k, v in asdict(sim).items() if k not in ("control_every", "fall")}
    return config_hash({"robot": asdict(robot), "physics": physics})
