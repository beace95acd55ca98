"""The result row of a trial, declared once: every column's name and type, in the order the store writes them.

A trial fills :data:`OUTCOME_COLUMNS`; the runner adds the trial's identity and provenance; the sweep adds the
cell's config columns (typed by the schema, :func:`sweep.run.store.config_columns`). The store refuses a row with a
column that is not declared here, naming it, rather than dropping it.
"""

from __future__ import annotations

import math

from sweep.trial.effort import EFFORT_COLUMNS, FEASIBILITY_COLUMNS, NO_RUN
from sweep.trial.metrics import METRIC_COLUMNS

KEY_COLUMNS: dict[str, type] = {
    "trial_key": str,
    "cell_key": str,
    "gait": str,
    "robot": str,
    "controller": str,
    "seed": int,
    "seed_index": int,
    "search_trial": int,  # the Optuna study's trial number of a search run (sweep/run/search/); null in a grid run
}
OUTCOME_COLUMNS: dict[str, type] = {
    "status": str,  # ok | fell | error
    "error": str,
    "error_kind": str,  # "" unless status is error: one of ERROR_KINDS
    "fell": bool,
    "fall_time_s": float,
    "fall_cause": str,
    **dict.fromkeys(METRIC_COLUMNS, float),
    **dict.fromkeys(EFFORT_COLUMNS, float),  # the run phase, against robot.envelope
    **FEASIBILITY_COLUMNS,  # feasible: no robot.feasibility limit crossed; the first crossed, or no_run
    "sim_steps": int,
    "wall_s": float,
    "body_length_m": float,
    "mass_kg": float,  # kg, with any payload of the perturb group
    "push_impulse_n_s": float,  # N*s of each push: mass_kg x |perturb.push_dv|; 0 without a push
    "randomized": str,  # the values drawn for perturb.randomize (JSON); "" without randomisation
}
ERROR_KINDS = ("config", "trial", "infrastructure")
"""Why a trial failed: ``config`` its own config was refused when it ran, ``trial`` it raised, ``infrastructure``
its worker died, it ran past trial_timeout_s or no worker was left to run it. A resume reruns ``infrastructure``
rows (the same trial may well succeed elsewhere); the others only with ``retry_errors=true``."""
RETRIED_KINDS = ("infrastructure",)

PROVENANCE_COLUMNS: dict[str, type] = {
    "harness_version": int,
    "project_version": str,
    "git_commit": str,
    "engine_version": str,
    "started_at": str,  # ISO 8601 UTC, when the trial started
    "host": str,
}


def empty_row() -> dict[str, object]:
    """The outcome columns of a trial that produced nothing yet: an error with no text, no steps."""
    row: dict[str, object] = dict.fromkeys(OUTCOME_COLUMNS, math.nan)
    row.update(
        status="error",
        error="",
        error_kind="",
        fell=False,
        fall_cause="",
        sim_steps=0,
        wall_s=0.0,
        randomized="",
        feasible=False,
        infeasible_cause=NO_RUN,
    )
    return row
