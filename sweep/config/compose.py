"""Where the config files are, and composing them with Hydra outside the command line (tests, tools, replay).

In a checkout the config directory is the top-level ``conf/`` a user edits; an installed wheel carries the same
files as ``sweep/_conf`` (pyproject.toml maps one to the other), so the harness runs from any directory.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from omegaconf import DictConfig

import cpg
from sweep.config.schema import register_schemas

_PACKAGE = Path(__file__).resolve().parent.parent  # sweep/
_CHECKOUT_CONF = _PACKAGE.parent / "conf"
_WHEEL_CONF = _PACKAGE / "_conf"
CONF_DIR = _CHECKOUT_CONF if (_CHECKOUT_CONF / "config.yaml").is_file() else _WHEEL_CONF
"""The Hydra config directory: the checkout's ``conf/``, else the copy installed with the package."""
HYDRA_VERSION_BASE = "1.3"
GROUPS = (
    "controller",
    "gait",
    "grid",
    "search",
    "cpg",
    "mapping",
    "sim",
    "robot",
    "trial",
    "perturb",
    "randomize",
    "experiment",
)
"""Config groups: a folder of ``conf/`` each, one option a file. ``experiment`` (none by default) is a global
package: a named result, which sets the keys of the other groups it needs."""


def compose_config(overrides: list[str] | tuple[str, ...] = (), config_dir: Path | str = CONF_DIR) -> DictConfig:
    """Compose ``config.yaml`` with Hydra overrides, outside a Hydra app (tests, tools). Raises Hydra's errors."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register_schemas()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(Path(config_dir).resolve()), version_base=HYDRA_VERSION_BASE):
        cfg = compose(config_name="config", overrides=list(overrides))
    return cfg


@functools.cache
def _primary(config_dir: Path) -> dict[str, Any]:
    return yaml.safe_load((config_dir / "config.yaml").read_text())


def hydra_run_settings(config_dir: Path = CONF_DIR) -> dict[str, Any]:
    """The ``hydra:`` section of ``config.yaml`` (run directory pattern...), for configs we generate (best.yaml)."""
    return _primary(Path(config_dir))["hydra"]


def default_option(group: str, config_dir: Path = CONF_DIR) -> str:
    """The option of ``group`` that ``config.yaml`` selects by default ("" if none, or null)."""
    for item in _primary(Path(config_dir))["defaults"]:
        if isinstance(item, dict) and group in item:
            return "" if item[group] is None else str(item[group])
    return ""


def options(group: str, config_dir: Path = CONF_DIR) -> list[str]:
    """The options of a config group: the names of its files, sorted."""
    return sorted(p.stem for p in (Path(config_dir) / group).glob("*.yaml"))


def gait_coupling(name: str, config_dir: Path = CONF_DIR) -> np.ndarray:
    """The (4, 4) coupling matrix of the gait file ``conf/gait/<name>.yaml``; ValueError naming the file."""
    path = Path(config_dir) / "gait" / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(
            f"gait {name!r} not found: expected {path} (known gaits: {', '.join(options('gait', config_dir))})"
        )
    stat = path.stat()  # read again once the file changes: a cell of a grid reads it, 10^4 cells read it once
    return _coupling_of(path, stat.st_mtime_ns, stat.st_size).copy()


@functools.lru_cache(maxsize=64)
def _coupling_of(path: Path, mtime_ns: int, size: int) -> np.ndarray:
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict) or "coupling" not in data:
        raise ValueError(f"{path}: expected a key 'coupling' holding a 4x4 matrix, found keys {list(data)}")
    return cpg.validate_coupling(data["coupling"], source=str(path))
