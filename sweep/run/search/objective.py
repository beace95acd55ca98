"""A point's value for the study, from the rows of its seeds: stable and feasible as ``make best`` says it, or a
failure.

Feasibility (every seed's row ``feasible``: inside ``robot.feasibility``'s allowances of the robot's real envelope)
reaches the sampler twice: every sampler is told an infeasible point as a failure worsened by its
:func:`violation` (the stated penalty CMA-ES and random search rank by), and the violation is the trial's Optuna
constraint (``Trial.set_constraint``, Optuna 5's form of ``constraints_func``), which TPE reads to rank
infeasible points by how far outside they are, and ``study.best_trial`` to skip them."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from sweep.config.schema import StabilityConfig
from sweep.run.search.space import Settings
from sweep.run.selection import cell_summary, stable_cells
from sweep.trial.effort import CAUSES

FAILED_SPEED_BLS = -1.0
"""What a failed point (a seed fell or errored, or its means break the stability limits) is told with
objective=speed: below any stable forward gait."""
FAILED_COT = 100.0
"""What a failed point, or one slower than speed_floor_bls, is told with objective=cot: above any cost of
transport the models reach (Laikago ~0.6, Bittle ~4)."""
NO_RUN_VIOLATION = 1.0
"""The violation of an infeasible point whose shares are all within their allowances (no run phase measured):
the largest a share can give."""


@dataclass
class Outcome:
    """A point's value and what the journal keeps of it."""

    value: float
    speed_bls: float | None  # mean of its seeds, BL/s
    cost_of_transport: float | None  # mean of its seeds
    seeds_up: int
    result: str  # "stable", or why the point failed
    violation: float = 0.0  # worst share of samples beyond a robot.feasibility allowance over the seeds; 0 feasible

    def attrs(self, cell_key: str) -> dict:
        """The trial's ``result`` attribute in the journal (what ``make optimize-report`` plots)."""
        return {
            "cell_key": cell_key,
            "speed_bls": self.speed_bls,
            "cost_of_transport": self.cost_of_transport,
            "seeds_up": self.seeds_up,
            "result": self.result,
            "violation": self.violation,
        }


def objective(rows: list[dict], settings: Settings, limits: StabilityConfig) -> Outcome:
    """A point's value from its seeds' rows: stable (:func:`sweep.run.selection.stable_cells`, as make best) or not."""
    df = pd.DataFrame(rows).assign(cell_key="point")
    summary = cell_summary(df, [])
    stable = not stable_cells(summary, limits).empty
    speed = float(summary["speed_bls"].iloc[0])
    cot = float(pd.to_numeric(df["cost_of_transport"], errors="coerce").mean())
    up = int((df["status"] == "ok").sum())
    over = violation(df)
    if up < len(df):
        kinds = df.loc[df["status"] != "ok", "status"].value_counts().to_dict()
        result = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    elif over > 0:
        causes = df.loc[~df["feasible"].astype(bool), "infeasible_cause"].value_counts().to_dict()
        result = "infeasible: " + ", ".join(f"{n} {c}" for c, n in sorted(causes.items()))
    elif not stable:
        result = "outside the stability limits"
    else:
        result = "stable"
    if settings.objective == "speed":
        value = speed if result == "stable" else FAILED_SPEED_BLS - over * abs(FAILED_SPEED_BLS)
    else:
        if result == "stable" and speed < settings.speed_floor_bls:
            result = f"slower than speed_floor_bls={settings.speed_floor_bls:g}"
        value = cot if result == "stable" and math.isfinite(cot) else FAILED_COT + over * abs(FAILED_COT)
    return Outcome(value, _finite(speed), _finite(cot), up, result, over)


def violation(df: pd.DataFrame) -> float:
    """How far the point's seeds are outside ``robot.feasibility``: the largest excess of a share over its
    allowance (``envelope_exceeded_share`` over ``robot.feasibility.envelope_exceeded_max``, ...) among the
    seeds, > 0 exactly when a seed's row is not ``feasible``; 0 for rows without the columns (an older harness)."""
    if "feasible" not in df or df["feasible"].astype(bool).all():
        return 0.0
    worst = 0.0
    for key in CAUSES:
        share, allowed = df.get(key.replace("_max", "_share")), df.get(f"robot.feasibility.{key}")
        if share is None or allowed is None:
            continue
        excess = pd.to_numeric(share, errors="coerce") - pd.to_numeric(allowed, errors="coerce")
        if excess.notna().any():
            worst = max(worst, float(excess.max()))
    return worst if worst > 0 else NO_RUN_VIOLATION


def _finite(v: float) -> float | None:
    """A number for the journal (JSON): None for NaN."""
    return v if math.isfinite(v) else None
