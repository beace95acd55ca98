"""Which cells of a run the real robot could make, and what the others would need from it.

A cell is feasible when every one of its seeds' rows is ``feasible`` (inside ``robot.feasibility``'s allowances of
the robot's real envelope, ``robot.envelope``), the rule of :mod:`sweep.run.selection`; rows that do not say (a
harness before the column) count as feasible. :func:`choose` is the best cell as the report shows it: the fastest
stable feasible cell, or, when no stable cell is feasible (a run on the paper's model), the fastest stable cell,
flagged, with what it would need from the real motors (:func:`needs`).
"""

from __future__ import annotations

from contextlib import suppress
from dataclasses import dataclass, replace

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sweep.config.schema import StabilityConfig
from sweep.run.selection import Choice, NoStableCell, cell_summary, limit_checks, select_best

COLUMNS = ("feasible", "infeasible_cause")
GROUPS = ("abduction", "hip", "knee")
PEAK = "torque_peak_nm_"
REASON = "infeasible on the robot's envelope ({cause})"
"""An excluded-cell reason, one per cause, worded as :func:`sweep.run.selection.limit_checks` words it."""


def feasible_rows(df: pd.DataFrame) -> pd.Series:
    """Bool per row: ``feasible``, or True where the rows do not say."""
    if "feasible" not in df.columns:
        return pd.Series(True, index=df.index)
    return df["feasible"].astype("boolean").fillna(True).astype(bool)


def cell_feasibility(df: pd.DataFrame, by: list[str] | str = "cell_key") -> pd.DataFrame:
    """Per cell (grouped ``by``): ``feasible`` (every seed), ``feasible_seeds`` and ``infeasible_cause``, the
    causes of its infeasible seeds, most frequent first (``envelope 2, range 1``; "" when feasible)."""
    ok = feasible_rows(df)
    cause = df["infeasible_cause"].astype(str) if "infeasible_cause" in df.columns else pd.Series("", df.index)
    d = pd.DataFrame({"_ok": ok, "_cause": cause.where(~ok, "")}, index=df.index)
    keys = [by] if isinstance(by, str) else list(by)
    d[keys] = df[keys]
    g = d.groupby(keys, dropna=False, sort=True)
    out = pd.DataFrame({"feasible": g["_ok"].all(), "feasible_seeds": g["_ok"].sum().astype(int)})
    out["infeasible_cause"] = g["_cause"].agg(_causes)
    return out


def _causes(causes: pd.Series) -> str:
    counts = causes[causes != ""].value_counts()
    return ", ".join(f"{c} {n}" for c, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


@dataclass(frozen=True)
class Best:
    """The report's best cell: the selection's choice, whether it is feasible and the rows of its seeds."""

    choice: Choice
    feasible: bool
    rows: pd.DataFrame
    feasible_cells: int


def choose(df: pd.DataFrame, axis_keys: list[str], limits: StabilityConfig, objective: str = "speed") -> Best:
    """The fastest stable feasible cell; else (none is) the fastest stable cell, ``feasible`` False.

    The choice's ``excluded`` counts every cell that fails a stability limit or, one reason a cause, feasibility;
    ``stable_cells`` counts the cells that pass both. NoStableCell if no cell is stable at all.
    """
    plain = df.drop(columns=[c for c in COLUMNS if c in df.columns])
    cells = cell_feasibility(df)
    ok_keys = cells.index[cells["feasible"]]
    robust = objective == "robust"
    summary = cell_summary(plain, axis_keys, survivors=robust)
    checks = limit_checks(summary, limits, robust)
    by_cause = _cause_cells(df, summary["cell_key"])
    excluded = {r: int(f.sum()) for r, f in checks.items() if f.any()}
    excluded.update({REASON.format(cause=c): int(hit.sum()) for c, hit in by_cause.items()})
    stable = ~pd.concat(checks, axis=1).any(axis=1).to_numpy()
    keep = stable & summary["cell_key"].isin(ok_keys).to_numpy()
    choice = None
    if len(ok_keys):
        with suppress(NoStableCell):  # no feasible cell is stable: the fastest stable one below, flagged
            choice = select_best(plain[plain["cell_key"].isin(ok_keys)], axis_keys, limits, objective)
    feasible = choice is not None
    if choice is None:
        choice = select_best(plain, axis_keys, limits, objective)  # NoStableCell if none is stable
    top = summary[summary["cell_key"] == choice.cell_key].iloc[0]
    edge = [  # a named axis (a board, a skill) has no edge: its values have no order
        k
        for k in axis_keys
        if summary[k].nunique() > 1
        and pd.api.types.is_numeric_dtype(summary[k])
        and not pd.api.types.is_bool_dtype(summary[k])
        and top[k] in (summary[k].min(), summary[k].max())
    ]
    choice = replace(choice, cells=len(summary), stable_cells=int(keep.sum()), excluded=excluded, on_edge=edge)
    return Best(choice, feasible, df[df["cell_key"] == choice.cell_key], int(cells["feasible"].sum()))


def _cause_cells(df: pd.DataFrame, cell_keys: pd.Series) -> dict[str, pd.Series]:
    """Per infeasible cause, which cells (in ``cell_keys``' order) have a seed with it."""
    bad = ~feasible_rows(df)
    if not bad.any():
        return {}
    cause = df["infeasible_cause"].astype(str)
    out = {}
    for c in sorted(set(cause[bad])):
        hit = (bad & (cause == c)).groupby(df["cell_key"]).any()
        out[c] = cell_keys.map(hit).fillna(False).astype(bool)
    return out


def envelope_of(config: DictConfig) -> dict[str, dict]:
    """Joint group -> its ``robot.envelope`` entry (peak_torque_nm, no_load_speed_rad_s...); groups it leaves out
    are absent."""
    env = OmegaConf.to_container(config.robot.get("envelope") or {}, resolve=True)
    return {g: env[g] for g in GROUPS if isinstance(env.get(g), dict)}


def peak_power_w(entry: dict) -> float:
    """W: the largest torque x speed on a joint's torque-speed line (flat to the corner, then falling to zero)."""
    peak, w0, corner = entry["peak_torque_nm"], entry["no_load_speed_rad_s"], entry.get("corner_speed_rad_s", 0.0)
    w = max(corner, w0 / 2)
    return peak * w * min(1.0, (w0 - w) / (w0 - corner))


def num(value: float) -> str:
    """A measured value as the card shows it: whole above 100, else three significant digits (a Bittle's 0.213)."""
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def needs(rows: pd.DataFrame, config: DictConfig) -> list[tuple[str, str]]:
    """(name, text) facts: what the seeds of one cell asked of the motors against the run's ``robot.envelope``:
    torque peaks per group, joint-speed peak, power, share of samples outside the envelope and its allowance."""
    env = envelope_of(config)
    facts = []
    peaks = []
    for g in GROUPS:
        col = f"{PEAK}{g}"
        if col in rows.columns and rows[col].notna().any():
            real = f" (envelope {env[g]['peak_torque_nm']:g})" if g in env else ""
            peaks.append(f"{g} {num(rows[col].max())}{real}")
    if peaks:
        facts.append(("torque peak", ", ".join(peaks) + " N·m, the largest of the seeds"))
    if "joint_speed_peak_rad_s" in rows.columns and rows["joint_speed_peak_rad_s"].notna().any():
        limit = ", ".join(f"{g} {e['no_load_speed_rad_s']:g}" for g, e in env.items())
        speed = f"{num(rows['joint_speed_peak_rad_s'].max())} rad/s"
        facts.append(("joint-speed peak", speed + (f" (envelope's no-load speed: {limit})" if limit else "")))
    if "power_mean_w" in rows.columns and rows["power_mean_w"].notna().any():
        top = ", ".join(f"{g} {num(peak_power_w(e))}" for g, e in env.items())
        facts.append(
            (
                "power",
                f"mean {num(rows['power_mean_w'].mean())} W, peak {num(rows['power_peak_w'].max())} W of all joints"
                + (f" (the envelope's most per joint: {top} W)" if top else ""),
            )
        )
    if "envelope_exceeded_share" in rows.columns and rows["envelope_exceeded_share"].notna().any():
        allowed = (OmegaConf.to_container(config.robot.get("feasibility") or {}) or {}).get("envelope_exceeded_max")
        limit = f" (allowed: {allowed:.1%})" if isinstance(allowed, (int, float)) else ""
        share = rows["envelope_exceeded_share"].mean()
        facts.append(("outside the envelope", f"{share:.1%} of joint samples, mean of the seeds{limit}"))
    return facts


def cells(n: int) -> str:
    """``n`` cell(s), in words: 1 cell, 2 cells."""
    return f"{n} cell" if n == 1 else f"{n} cells"


def excluded_text(choice: Choice) -> str:
    """The cells the choice left out and why: the total first (cells not stable and feasible), then each limit's
    count, which may add up to more (a cell that fails several limits is counted under each)."""
    out = choice.cells - choice.stable_cells
    several = " (a cell may fail several limits)" if sum(choice.excluded.values()) > out else ""
    reasons = "; ".join(f"{r}: {cells(n)}" for r, n in choice.excluded.items())
    return f"{out} of {cells(choice.cells)}{several} — {reasons}"
