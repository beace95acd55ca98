"""A point's value for the study, from the rows of its seeds: stable as ``make best`` says it, or a failure."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from sweep.config.schema import StabilityConfig
from sweep.run.search.space import Settings
from sweep.run.selection import cell_summary, stable_cells

FAILED_SPEED_BLS = -1.0
"""What a failed point (a seed fell or errored, or its means break the stability limits) is told with
objective=speed: below any stable forward gait."""
FAILED_COT = 100.0
"""What a failed point, or one slower than speed_floor_bls, is told with objective=cot: above any cost of
transport the models reach (Laikago ~0.6, Bittle ~4)."""


@dataclass
class Outcome:
    """A point's value and what the journal keeps of it."""

    value: float
    speed_bls: float | None  # mean of its seeds, BL/s
    cost_of_transport: float | None  # mean of its seeds
    seeds_up: int
    result: str  # "stable", or why the point failed

    def attrs(self, cell_key: str) -> dict:
        """The trial's ``result`` attribute in the journal (what ``make optimize-report`` plots)."""
        return {
            "cell_key": cell_key,
            "speed_bls": self.speed_bls,
            "cost_of_transport": self.cost_of_transport,
            "seeds_up": self.seeds_up,
            "result": self.result,
        }


def objective(rows: list[dict], settings: Settings, limits: StabilityConfig) -> Outcome:
    """A point's value from its seeds' rows: stable (:func:`sweep.run.selection.stable_cells`, as make best) or not."""
    df = pd.DataFrame(rows).assign(cell_key="point")
    summary = cell_summary(df, [])
    stable = not stable_cells(summary, limits).empty
    speed = float(summary["speed_bls"].iloc[0])
    cot = float(pd.to_numeric(df["cost_of_transport"], errors="coerce").mean())
    up = int((df["status"] == "ok").sum())
    if up < len(df):
        kinds = df.loc[df["status"] != "ok", "status"].value_counts().to_dict()
        result = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    elif not stable:
        result = "outside the stability limits"
    else:
        result = "stable"
    if settings.objective == "speed":
        value = speed if stable else FAILED_SPEED_BLS
    else:
        if stable and speed < settings.speed_floor_bls:
            result = f"slower than speed_floor_bls={settings.speed_floor_bls:g}"
        value = cot if result == "stable" and math.isfinite(cot) else FAILED_COT
    return Outcome(value, _finite(speed), _finite(cot), up, result)


def _finite(v: float) -> float | None:
    """A number for the journal (JSON): None for NaN."""
    return v if math.isfinite(v) else None
