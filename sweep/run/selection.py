"""Which cell of a run is best: the fastest mean speed (BL/s) among cells that stayed up, stable and feasible.

Feasible: every seed's row ``feasible``, inside ``robot.feasibility``'s allowances of the robot's real envelope
(rows of a harness before it are not judged). A cell that is not is excluded and counted by its seeds' causes,
as the stability limits are; ``feasibility=False`` asks for the fastest stable cell whatever the motors could
make (what a run on the paper's model says beside its figures when no cell is feasible).

The one definition of "best": the sweep's summary and ``python -m analysis.best`` both call :func:`select_best`.
With ``objective="robust"`` a cell need not keep every seed up: it is ranked by its survival-weighted speed (the
share of its seeds that stayed up times their mean speed), for runs whose seeds differ in more than their start
(``randomize=<preset>``, pushes, terrain); the stability limits then apply to the means of the seeds that stayed up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sweep.config.schema import StabilityConfig
from sweep.run.tables import pd

OBJECTIVES = ("speed", "robust")
"""How cells are ranked: ``speed`` the fastest of the cells that kept every seed up; ``robust`` the highest
survival-weighted speed (survival x mean speed_bls of the seeds that stayed up)."""


INFEASIBLE = "infeasible: "
"""Prefix of :func:`cell_summary`'s columns, one a cause (``infeasible: envelope``): a seed of the cell has it."""

PEAK = "torque_peak_nm_"  # the effort columns' prefix, one a joint group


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
    objective: str = "speed"  # one of OBJECTIVES
    survival: float = 1.0  # share of the cell's seeds that stayed up
    score: float = float("nan")  # the ranked value: speed_bls, or survival x speed_bls (robust)
    feasible: bool = True  # every seed inside robot.feasibility (True for rows that do not say)
    envelope_exceeded_share: float | None = None  # mean over the seeds: joint samples outside the envelope
    torque_peak_nm: dict | None = None  # joint group -> the largest peak torque of the seeds, N*m


def cell_summary(df: pd.DataFrame, axis_keys: list[str], survivors: bool = False) -> pd.DataFrame:
    """Per cell: means over seeds of the stability metrics and the speed, whether every seed stayed up, the share
    that did (``survival``) and ``score`` (the mean speed; with ``survivors``, survival x the mean speed).

    ``survivors``: means over the seeds that stayed up (NaN for a cell with none), and ``all_ok`` only says that
    no seed failed with an error.
    """
    g = df.groupby("cell_key", sort=True)
    rows = df[df["status"] == "ok"] if survivors else df
    out = rows.groupby("cell_key", sort=True).agg(
        speed_bls=("speed_bls", "mean"),
        speed_mps=("speed_mps", "mean"),
        distance_m=("distance_m", "mean"),
        roll_rms_rad=("roll_rms_rad", "mean"),
        pitch_rms_rad=("pitch_rms_rad", "mean"),
    )
    out.insert(3, "lateral_m", abs_means(rows["lateral_m"], rows["cell_key"]))
    out.insert(4, "yaw_rad", abs_means(rows["yaw_rad"], rows["cell_key"]))
    out = out.reindex(g["trial_key"].count().index)
    if {"slew_saturation", "torque_saturation"} <= set(rows.columns):  # rows of a harness that counts them
        busiest = rows[["slew_saturation", "torque_saturation"]].max(axis=1, skipna=True)
        out["saturation"] = busiest.groupby(rows["cell_key"], sort=True).mean()
    out["seeds"] = g["trial_key"].count()
    up = (df["status"] == "ok").astype(bool)
    out["survival"] = up.groupby(df["cell_key"], sort=True).mean().astype(float)
    kept = (df["status"] != "error").astype(bool) if survivors else up
    out["all_ok"] = kept.groupby(df["cell_key"], sort=True).all()
    out["score"] = out["survival"] * out["speed_bls"] if survivors else out["speed_bls"]
    if "feasible" in rows.columns:  # rows of a harness that judges them against the robot's envelope
        _feasibility(out, rows)
    for key in axis_keys:
        out[key] = g[key].first()
    return out.reset_index()


def _feasibility(out: pd.DataFrame, rows: pd.DataFrame) -> None:
    """Add to ``out`` (indexed by cell key) ``feasible`` (every row of the cell is), one :data:`INFEASIBLE` column
    per cause its rows give, the mean ``envelope_exceeded_share`` and the largest ``torque_peak_nm_<group>``."""
    by = rows["cell_key"]
    bad = ~rows["feasible"].fillna(True).astype(bool)
    out["feasible"] = (~bad).groupby(by, sort=True).all().reindex(out.index, fill_value=True).astype(bool)
    cause = rows["infeasible_cause"].astype(str).where(bad, "")
    for c in sorted(set(cause[bad])):
        hit = (cause == c).groupby(by, sort=True).any()
        out[f"{INFEASIBLE}{c}"] = hit.reindex(out.index, fill_value=False).astype(bool)
    if "envelope_exceeded_share" in rows.columns:
        out["envelope_exceeded_share"] = rows["envelope_exceeded_share"].groupby(by, sort=True).mean()
    for col in [c for c in rows.columns if c.startswith(PEAK)]:
        out[col] = rows[col].groupby(by, sort=True).max()


def abs_means(values: pd.Series, by: pd.Series) -> pd.Series:
    """Per value of ``by`` (sorted), the mean of ``|values|`` over its rows, NaN skipped (NaN if none): the value
    of ``values.groupby(by).agg(lambda s: s.abs().mean())`` bit for bit (each group summed as ``Series.mean``
    sums it, numpy's sum over the group's rows in their order), without calling pandas once per group (seconds
    at 10^4 cells)."""
    codes, groups = pd.factorize(by, sort=True)
    means = np.full(len(groups), np.nan)
    if len(groups):
        order = np.argsort(codes, kind="stable")
        magnitude = np.abs(values.to_numpy(dtype=float)[order])
        missing = np.isnan(magnitude)
        magnitude[missing] = 0.0
        starts = np.flatnonzero(np.r_[True, np.diff(codes[order]) != 0])
        ends = np.r_[starts[1:], len(order)]
        sums = np.array([magnitude[a:b].sum() for a, b in zip(starts, ends, strict=True)])
        counts = (ends - starts) - np.add.reduceat(missing, starts)
        np.divide(sums, counts, out=means, where=counts > 0)
    return pd.Series(means, index=pd.Index(groups, name=by.name))


def limit_checks(
    summary: pd.DataFrame, limits: StabilityConfig, robust: bool = False, feasibility: bool = True
) -> dict[str, pd.Series]:
    """Per reason, which cells fail it: a seed fell or failed (robust: a seed failed, or none stayed up), a mean
    outside a stability limit, or (``feasibility``) a seed outside the robot's envelope, one reason a cause.
    Saturation counts only where rows report it (NaN: a robot without servo limits passes)."""
    first = (
        {"a seed failed or none stayed up": ~summary["all_ok"] | (summary["survival"] == 0)}
        if robust
        else {"a seed fell or failed": ~summary["all_ok"]}
    )
    checks = {
        **first,
        f"lateral drift > {limits.lateral_max_frac:g} x distance": summary["lateral_m"]
        > limits.lateral_max_frac * summary["distance_m"],
        f"|yaw| > {limits.yaw_max_rad:g} rad": summary["yaw_rad"] > limits.yaw_max_rad,
        f"roll RMS > {limits.roll_rms_max_rad:g} rad": summary["roll_rms_rad"] > limits.roll_rms_max_rad,
        f"pitch RMS > {limits.pitch_rms_max_rad:g} rad": summary["pitch_rms_rad"] > limits.pitch_rms_max_rad,
    }
    limit = limits.saturation_max
    if "saturation" in summary and isinstance(limit, (int, float)):  # a limits object from before it: no limit
        checks[f"servo saturation > {limit:.0%}"] = summary["saturation"] > limit
    if feasibility:
        for col in [c for c in summary.columns if c.startswith(INFEASIBLE)]:
            checks[f"infeasible on the robot's envelope ({col[len(INFEASIBLE) :]})"] = summary[col].astype(bool)
    return checks


def stable_cells(
    summary: pd.DataFrame, limits: StabilityConfig, robust: bool = False, feasibility: bool = True
) -> pd.DataFrame:
    """Cells where no seed fell or failed (robust: none failed and one stayed up), the mean drift (relative to
    the distance walked), |yaw| and roll/pitch RMS keep within ``limits`` and (``feasibility``) every seed is
    feasible."""
    failing = pd.concat(limit_checks(summary, limits, robust, feasibility), axis=1).any(axis=1)
    return summary[~failing]


def select_best(
    df: pd.DataFrame, axis_keys: list[str], limits: StabilityConfig, objective: str = "speed", feasibility: bool = True
) -> Choice:
    """The stable, feasible cell with the highest mean speed_bls (``objective="robust"``: survival-weighted speed);
    ties go to the smaller axis values, then the cell key. ``feasibility=False``: the robot's envelope is not a
    limit (the fastest stable cell, feasible or not; :attr:`Choice.feasible` says which)."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    robust = objective == "robust"
    summary = cell_summary(df, axis_keys, survivors=robust)
    stable = stable_cells(summary, limits, robust, feasibility)
    checks = limit_checks(summary, limits, robust, feasibility)
    excluded = {reason: int(fails.sum()) for reason, fails in checks.items() if fails.any()}
    if stable.empty:
        why = "; ".join(f"{n} cell{'' if n == 1 else 's'}: {reason}" for reason, n in excluded.items())
        raise NoStableCell(
            f"no stable cell among {len(summary)} ({why}); loosen the limits (python -m analysis.best --help) "
            "or sweep elsewhere"
        )
    ranked = stable.sort_values(
        ["score", *axis_keys, "cell_key"], ascending=[False, *([True] * len(axis_keys)), True], kind="stable"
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
        objective=objective,
        survival=float(top["survival"]),
        score=float(top["score"]),
        feasible=bool(top["feasible"]) if "feasible" in top else True,
        envelope_exceeded_share=float(top["envelope_exceeded_share"]) if "envelope_exceeded_share" in top else None,
        torque_peak_nm={c.removeprefix(PEAK): float(top[c]) for c in top.index if c.startswith(PEAK)} or None,
    )
