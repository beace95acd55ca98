"""Which cell of a run is best: the fastest mean speed (BL/s) among cells that stayed up and stayed stable.

The one definition of "best": the sweep's summary and ``python -m analysis.best`` both call :func:`select_best`.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from .schema import StabilityConfig


class NoStableCell(RuntimeError):
    """No cell of a run keeps every limit; the message says how many cells fail which limit."""


@dataclass(frozen=True)
class Choice:
    cell_key: str
    values: dict  # axis key -> value
    speed_bls: float
    speed_mps: float
    distance_m: float
    seeds: int
    stable_cells: int
    cells: int
    excluded: dict  # reason -> number of cells (a cell may fail several limits)
    on_edge: list  # axis keys at whose first or last value the chosen cell sits


def cell_summary(df: pd.DataFrame, axis_keys: list[str]) -> pd.DataFrame:
    """Per cell: means over seeds of the stability metrics and the speed, and whether every seed stayed up."""
    g = df.groupby("cell_key", sort=True)
    out = g.agg(
        speed_bls=("speed_bls", "mean"),
        speed_mps=("speed_mps", "mean"),
        distance_m=("distance_m", "mean"),
        lateral_m=("lateral_m", lambda s: s.abs().mean()),
        yaw_rad=("yaw_rad", lambda s: s.abs().mean()),
        roll_rms_rad=("roll_rms_rad", "mean"),
        pitch_rms_rad=("pitch_rms_rad", "mean"),
        seeds=("trial_key", "count"),
        all_ok=("status", lambda s: bool((s == "ok").all())),
    )
    if {"slew_saturation", "torque_saturation"} <= set(df.columns):  # rows of a harness that counts them
        busiest = df[["slew_saturation", "torque_saturation"]].max(axis=1, skipna=True)
        out["saturation"] = busiest.groupby(df["cell_key"], sort=True).mean()
    for key in axis_keys:
        out[key] = g[key].first()
    return out.reset_index()


def limit_checks(summary: pd.DataFrame, limits: StabilityConfig) -> dict[str, pd.Series]:
    """Per reason, which cells fail it: a seed fell or failed, or a mean outside a stability limit. Saturation
    counts only where rows report it (NaN: a robot without servo limits passes)."""
    checks = {
        "a seed fell or failed": ~summary["all_ok"],
        f"lateral drift > {limits.lateral_max_frac:g} x distance": summary["lateral_m"]
        > limits.lateral_max_frac * summary["distance_m"],
        f"|yaw| > {limits.yaw_max_rad:g} rad": summary["yaw_rad"] > limits.yaw_max_rad,
        f"roll RMS > {limits.roll_rms_max_rad:g} rad": summary["roll_rms_rad"] > limits.roll_rms_max_rad,
        f"pitch RMS > {limits.pitch_rms_max_rad:g} rad": summary["pitch_rms_rad"] > limits.pitch_rms_max_rad,
    }
    limit = limits.saturation_max
    if "saturation" in summary and isinstance(limit, (int, float)):  # a limits object from before it: no limit
        checks[f"servo saturation > {limit:.0%}"] = summary["saturation"] > limit
    return checks


def stable_cells(summary: pd.DataFrame, limits: StabilityConfig) -> pd.DataFrame:
    """Cells where no seed fell or failed and the mean drift (relative to the distance walked), |yaw| and
    roll/pitch RMS keep within ``limits``."""
    failing = pd.concat(limit_checks(summary, limits), axis=1).any(axis=1)
    return summary[~failing]


def select_best(df: pd.DataFrame, axis_keys: list[str], limits: StabilityConfig) -> Choice:
    """The stable cell with the highest mean speed_bls; ties go to the smaller axis values, then the cell key."""
    summary = cell_summary(df, axis_keys)
    stable = stable_cells(summary, limits)
    excluded = {reason: int(fails.sum()) for reason, fails in limit_checks(summary, limits).items() if fails.any()}
    if stable.empty:
        why = "; ".join(f"{n} cells: {reason}" for reason, n in excluded.items())
        raise NoStableCell(
            f"no stable cell among {len(summary)} ({why}); loosen the limits (python -m analysis.best --help) "
            "or sweep elsewhere"
        )
    ranked = stable.sort_values(
        ["speed_bls", *axis_keys, "cell_key"], ascending=[False, *([True] * len(axis_keys)), True], kind="stable"
    )
    top = ranked.iloc[0]
    return Choice(
        cell_key=str(top["cell_key"]),
        values={k: top[k].item() if hasattr(top[k], "item") else top[k] for k in axis_keys},
        speed_bls=float(top["speed_bls"]),
        speed_mps=float(top["speed_mps"]),
        distance_m=float(top["distance_m"]),
        seeds=int(top["seeds"]),
        stable_cells=len(stable),
        cells=len(summary),
        excluded=excluded,
        on_edge=[k for k in axis_keys if summary[k].nunique() > 1 and top[k] in (summary[k].min(), summary[k].max())],
    )
