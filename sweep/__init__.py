"""Sweeps of CPG gaits in PyBullet: robots, simulation, trials, grids, parallel runner, Parquet store.

``python -m sweep gait=trot grid=omega`` runs a grid; :func:`run_trial` runs one trial of a resolved config.
The simulator is imported on first use of :func:`run_trial` or :func:`simulate`, so that config-only users
(the Bittle replay) do not load PyBullet.
"""

from .config import ConfigError, compose_config, trial_spec

__all__ = ["ROW_COLUMNS", "ConfigError", "compose_config", "run_trial", "simulate", "trial_spec"]


def __getattr__(name: str):
    if name in ("ROW_COLUMNS", "run_trial", "simulate"):
        from . import trial

        return getattr(trial, name)
    raise AttributeError(f"module 'sweep' has no attribute {name!r}")
