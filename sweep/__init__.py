"""Sweeps of CPG gaits in PyBullet: robots, simulation, trials, grids, parallel runner, Parquet store.

``python -m sweep gait=trot grid=omega`` runs a grid; :func:`run_trial` runs one trial of a resolved config.
"""

from .config import ConfigError, compose_config, trial_spec
from .trial import ROW_COLUMNS, run_trial, simulate

__all__ = ["ROW_COLUMNS", "ConfigError", "compose_config", "run_trial", "simulate", "trial_spec"]
