"""A run's summary, grid or study: counts, the best cell (as ``make best`` picks it), throughput, and its lines."""

from __future__ import annotations

import math
from collections.abc import Collection
from pathlib import Path

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sweep.config.errors import ConfigError
from sweep.config.identity import cell_key
from sweep.config.schema import StabilityConfig
from sweep.run.selection import Choice, NoStableCell, select_best
from sweep.run.tables import pd
from sweep.trial.spec import trial_config

BEST_NAME = "best.yaml"
"""The best cell's config in a run directory (``make best`` writes it), which reruns that cell."""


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
        "cell_key": choice.cell_key,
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
    made_from = best_yaml_cell(run_dir)
    stale = made_from is not None and (best is None or made_from != best["cell_key"])
    return {
        "stale_best": str(run_dir / BEST_NAME) if stale else "",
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


def best_yaml_cell(run_dir: Path) -> str | None:
    """The cell key of the run's best.yaml, or None without one (or one that is not a run's config)."""
    path = Path(run_dir) / BEST_NAME
    if not path.is_file():
        return None
    try:
        cfg = OmegaConf.load(path)
        for key in ("defaults", "hydra"):
            cfg.pop(key, None)
        return cell_key(trial_config(cfg))
    except (OSError, ValueError, ConfigError, OmegaConfBaseException, yaml.YAMLError):
        return ""  # a file that is not a run's config holds no cell of this run


def _where(b: dict) -> str:
    where = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in b["cell"].items())
    return where or "the single cell"


def _of_planned(seeds: int, s: dict) -> str:
    """`` of 3 planned`` when a cell has fewer seeds in than the run plans (``seeds_planned``), else ""."""
    planned = s.get("seeds_planned")
    return f" of {planned} planned" if planned and seeds < planned else ""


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
    if s.get("missing"):
        lines.append(
            f"partial    {s['trials'] - s['missing']} of {s['trials']} planned trials are in: {s['missing']} have no "
            "result (a worker lost, or none left to run them); the same command with resume=<run> runs them"
        )
    b = s["best"]
    if b:
        lines.append(
            f"best       {_where(b)}: {b['speed_bls']:.3f} BL/s ({b['speed_mps']:.3f} m/s, "
            f"{b['distance_m']:.2f} m) mean of {b['seeds']}{_of_planned(b['seeds'], s)} seed(s), none fell, "
            "within the stability limits "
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
    if s.get("stale_best"):
        lines.append(
            f"best.yaml  {s['stale_best']} holds another cell than this run's best (written before a resume, or by "
            "another objective or limits): make best rewrites it"
        )
    if study:
        lines.append(study)
    lines.append(f"dataset    {s['results']}")
    if s["trials_run"]:
        lines.append(
            f"throughput {s['simulated_s']:.0f} simulated s in {s['wall_s']:.1f} wall s "
            f"= {s['throughput']:.1f} x real time"
        )
    return "\n".join(lines)
