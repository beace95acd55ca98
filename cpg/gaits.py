"""Gaits are data: each ``conf/gait/<name>.yaml`` holds the 4x4 coupling matrix of Figure 3.

A user adds a gait by adding a file; :func:`coupling_matrix` validates it and names the file when it is wrong.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from .network import validate_coupling

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
"""The project's Hydra config directory (``conf/`` at the top of the checkout)."""

GAIT_DIR = CONF_DIR / "gait"


def available_gaits(directory: Path = GAIT_DIR) -> list[str]:
    """Names of the gait files in ``directory``, sorted."""
    return sorted(p.stem for p in Path(directory).glob("*.yaml"))


def coupling_matrix(name: str, directory: Path = GAIT_DIR) -> np.ndarray:
    """The (4, 4) coupling matrix of gait ``name`` from ``<directory>/<name>.yaml`` (key ``coupling``)."""
    path = Path(directory) / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(available_gaits(directory)) or "none"
        raise ValueError(f"gait {name!r} not found: expected {path} (known gaits: {known})")
    with path.open() as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, dict) or "coupling" not in data:
        raise ValueError(f"{path}: expected a key 'coupling' holding a 4x4 matrix, found keys {list(data)}")
    return validate_coupling(data["coupling"], source=str(path))
