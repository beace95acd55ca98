"""Sweeps of gait controllers in a physics engine: robots, simulation, trials, grids, parallel runner, Parquet store.

``python -m sweep gait=trot grid=omega`` runs a grid; :func:`run_trial` runs one trial of a resolved config.
The physics engine is imported on first use of :func:`run_trial` or :func:`simulate`, so that config-only users
(the Bittle replay) do not load it. ``docs/architecture.md`` shows how the modules fit together. Every name here
is imported on first use: ``import sweep.<module>`` (a worker process, the command line) loads only that module.
"""

from __future__ import annotations

import importlib

__all__ = ["ROW_COLUMNS", "ConfigError", "compose_config", "run_trial", "simulate", "trial_spec"]

_HOME = {
    "ROW_COLUMNS": "sweep.trial.episode",
    "run_trial": "sweep.trial.episode",
    "simulate": "sweep.trial.episode",
    "ConfigError": "sweep.config.errors",
    "compose_config": "sweep.config.compose",
    "trial_spec": "sweep.trial.spec",
}


def __getattr__(name: str):
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module 'sweep' has no attribute {name!r}")
