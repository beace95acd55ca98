"""Sweeps of gait controllers in a physics engine: robots, simulation, trials, grids, parallel runner, Parquet store.

``python -m sweep gait=trot grid=omega`` runs a grid; :func:`run_trial` runs one trial of a resolved config.
The physics engine is imported on first use of :func:`run_trial` or :func:`simulate`, so that config-only users
(the Bittle replay) do not load it. ``docs/architecture.md`` shows how the modules fit together.
"""

from sweep.config.compose import compose_config
from sweep.config.errors import ConfigError
from sweep.trial.spec import trial_spec

__all__ = ["ROW_COLUMNS", "ConfigError", "compose_config", "run_trial", "simulate", "trial_spec"]


def __getattr__(name: str):
    if name in ("ROW_COLUMNS", "run_trial", "simulate"):
        from sweep.trial import episode

        return getattr(episode, name)
    raise AttributeError(f"module 'sweep' has no attribute {name!r}")
