"""A run's summary, grid or study: counts, the best cell (as ``make best`` picks it), throughput, and its lines."""

from __future__ import annotations

import math
from collections.abc import Collection
from pathlib import Path

from sweep.config.schema import StabilityConfig
from sweep.run.selection import Choice, NoStableCell, select_best
from sweep.run.tables import pd


def best_cell(
    mine: pd.DataFrame, axis_keys: list[str], limits: StabilityConfig
) -> tuple[dict | None, str, dict | None]:
    """(the best cell of ``mine`` as the summary says it, or None; why there is none, or ""; the fastest stable
    cell if it is outside the robot's envelope and faster than the best, or None).

    The best is stable and feasible (:func:`select_best`). With no feasible cell the fastest stable one is still
    given, as infeasible: a run on the paper's model shows its figures, and beside them that the robot could not."""
    if not len(mine):
        return None, "no trial ran", None
    try:
        anyway = select_best(mine, axis_keys, limits, feasibility=False)
    except NoStableCell as exc:
        return None, str(exc), None
    try:
        choice = select_best(mine, axis_keys, limits)
    except NoStableCell as exc:
        return None, str(exc), _cell(anyway)
    fast = _cell(anyway) if not anyway.feasible and anyway.cell_key != choice.cell_key else None
    return _cell(choice), "", fast


def _cell(choice: Choice) -> dict:
    """What the summary says of a chosen cell."""
    return {
        "cell": choice.values,
        "speed_bls": choice.speed_bls,
        "speed_mps": choice.speed_mps,
        "distance_m": choice.distance_m,
        "seeds": choice.seeds,
        "stable_cells": choice.stable_cells,
        "feasible": choice.feasible,
        "envelope_exceeded_share": choice.envelope_exceeded_share,
        "torque_peak_nm": choice.torque_peak_nm,
    }


def summarize(
    df: pd.DataFrame,
    axis_keys: list[str],
    cell_keys: Collection[str],
    trials: int,
    run_dir: Path,
    wall_s: float,
    stats: dict,
    dt_s: float,
    limits: StabilityConfig,
) -> dict:
    """Counts of the rows of ``cell_keys`` in ``df``, the best of those cells (:func:`select_best`), throughput.

    ``trials`` is how many trials the run holds; ``stats`` the tally of those run now (wall_s of wall time, in
    physics steps of ``dt_s`` s).
    """
    mine = df[df["cell_key"].isin(set(cell_keys))]
    best, why_none, fastest_infeasible = best_cell(mine, axis_keys, limits)
    simulated = stats["sim_steps"] * dt_s
    return {
        "run_dir": str(run_dir),
        "trials": trials,
        "trials_run": stats["run"],
        "falls": int((mine["status"] == "fell").sum()) if len(mine) else 0,
        "errors": int((mine["status"] == "error").sum()) if len(mine) else 0,
        "cells": len(cell_keys),
        "axes": axis_keys,
        "best": best,
        "why_no_best": why_none,
        "fastest_infeasible": fastest_infeasible,
        "wall_s": wall_s,
        "simulated_s": simulated,
        "throughput": simulated / wall_s if wall_s > 0 else math.nan,
        "body_length": str(mine["robot.body_length.definition"].iloc[0]) if len(mine) else "",
    }


def _where(b: dict) -> str:
    where = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in b["cell"].items())
    return where or "the single cell"


def format_summary(s: dict, study: str = "") -> str:
    """The summary's lines; ``study``, a search's own lines (:func:`sweep.run.search.format_search`), above the
    dataset's."""
    lines = [
        f"run        {s['run_dir']}",
        f"trials     {s['trials']} in {s['cells']} cells ({s['trials_run']} run now"
        + (f", {s['retried']} of them retried" if s.get("retried") else "")
        + f", {s['skipped']} already done)",
        f"falls      {s['falls']}    errors {s['errors']}"
        + (f"    workers lost {s['lost_workers']}" if s.get("lost_workers") else ""),
    ]
    b = s["best"]
    if b:
        lines.append(
            f"best       {_where(b)}: {b['speed_bls']:.3f} BL/s ({b['speed_mps']:.3f} m/s, "
            f"{b['distance_m']:.2f} m) mean of {b['seeds']} seed(s), none fell, within the stability limits "
            f"and the robot's envelope ({b['stable_cells']} of {s['cells']} cells stable and feasible)"
        )
        lines.append(f"           BL = {s['body_length']}")
    else:
        lines.append(f"best       none: {s['why_no_best']}")
    fast = s.get("fastest_infeasible")
    if fast:
        peaks = ", ".join(f"{g} {v:.0f}" for g, v in (fast["torque_peak_nm"] or {}).items() if math.isfinite(v))
        lines.append(
            f"{'fastest' if b else 'stable':<10} {_where(fast)}: {fast['speed_bls']:.3f} BL/s "
            f"({fast['speed_mps']:.3f} m/s), stable but INFEASIBLE on the robot's envelope: "
            f"{fast['envelope_exceeded_share']:.1%} of joint samples outside it, torque peaks {peaks or 'n/a'} N*m"
        )
        if not b:
            which = f"none of the {s['cells']} cells is" if s["cells"] > 1 else "the cell is not"
            lines.append(f"           {which} feasible on the robot's envelope")
            lines.append(f"           BL = {s['body_length']}")
    if study:
        lines.append(study)
    lines.append(f"dataset    {s['results']}")
    if s["trials_run"]:
        lines.append(
            f"throughput {s['simulated_s']:.0f} simulated s in {s['wall_s']:.1f} wall s "
            f"= {s['throughput']:.1f} x real time"
        )
    return "\n".join(lines)
