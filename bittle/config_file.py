"""The config a replay runs: a resolved config file (a run's ``best.yaml``), and the project's Bittle description.

What is sent to a robot comes from the file alone: every trial group must be there, complete; nothing is filled
in from defaults (the checked spec refuses a missing key, naming it).
"""

from __future__ import annotations

from pathlib import Path

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sweep.config.compose import compose_config
from sweep.config.errors import ConfigError, first_line
from sweep.config.schema import TRIAL_GROUPS, RobotConfig
from sweep.trial.spec import trial_spec

BITTLE_OVERRIDES = ("robot=bittle", "grid=none")
"""The project's Bittle description, for configs from a robot without a ``firmware`` section."""


def project_bittle() -> RobotConfig:
    """The project's Bittle description (``conf/robot/bittle.yaml``), typed and checked."""
    return trial_spec(compose_config(list(BITTLE_OVERRIDES))).robot


def load_config(path: Path | str) -> dict:
    """The trial groups of a resolved config file, as plain data; ConfigError (one line) naming what is wrong."""
    path = Path(path)
    if path.is_dir():  # a run directory given for its best config
        best = path / "best.yaml"
        there = "it holds one" if best.is_file() else f"`make best RUN={path}` writes it"
        raise ConfigError(f"{path} is a directory: expected a resolved config file such as {best} ({there})")
    if not path.is_file():
        raise ConfigError(f"config file {path} not found: expected a resolved config such as <run>/best.yaml")
    try:
        data = yaml.safe_load(path.read_text())
    except UnicodeDecodeError:
        raise ConfigError(
            f"{path} is not a text file: expected a resolved config (YAML) such as <run>/best.yaml"
        ) from None
    except yaml.YAMLError as exc:
        first = first_line(exc) or "syntax error"
        raise ConfigError(f"{path} is not valid YAML: {first}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold a mapping of config groups, got {type(data).__name__}")
    missing = [g for g in TRIAL_GROUPS if g not in data]
    if missing:
        raise ConfigError(f"{path} lacks the config groups {', '.join(missing)} (expected {', '.join(TRIAL_GROUPS)})")
    try:  # resolves interpolations between trial groups, if a file kept any
        return OmegaConf.to_container(OmegaConf.create({g: data[g] for g in TRIAL_GROUPS}), resolve=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"{path}: {first_line(exc)}") from None
