"""A sweep from start to summary: check every input, run what is missing, store rows as they finish, summarise."""

from __future__ import annotations

import datetime as dt
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from .errors import ConfigError, StoreError
from .grid import Axis, Cell, Task, parse_axes, tasks
from .identity import HARNESS_VERSION
from .overrides import axis_conflicts
from .runner import TrialRunner, backend
from .schema import BACKENDS, StabilityConfig
from .selection import NoStableCell, select_best
from .spec import trial_config
from .store import CONFIG_NAME, ResultStore, config_columns, load_results, run_schema, stored_harness_versions

PROJECT_ROOT = Path(__file__).resolve().parent.parent


@dataclass
class SweepPlan:
    """A checked sweep: its axes, cells and trials, and each cell's config columns."""

    axes: list[Axis]
    cells: list[Cell]
    tasks: list[Task]
    columns: dict[str, dict] = field(default_factory=dict)  # cell key -> config columns


def plan_sweep(cfg: DictConfig) -> SweepPlan:
    """Validate every key and every cell before the first trial; load each robot once to check its joints."""
    from .sim import World, model_fingerprint, world_key

    if cfg.backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {cfg.backend!r}")
    if cfg.n_jobs == 0 or cfg.n_jobs < -1:
        raise ConfigError(f"n_jobs must be >= 1 or -1 (all cores), got {cfg.n_jobs!r}")
    if not (
        isinstance(cfg.trial_timeout_s, (int, float)) and math.isfinite(cfg.trial_timeout_s) and cfg.trial_timeout_s > 0
    ):
        raise ConfigError(f"trial_timeout_s must be > 0 (s), got {cfg.trial_timeout_s!r}")
    stability_limits(cfg)
    axes, cells, task_list = tasks(cfg, model_fingerprint)
    seen = set()
    for cell in cells:
        key = world_key(cell.spec.robot, cell.spec.sim)
        if key not in seen:  # joint and link names, URDF path: checked by building the world once
            World(cell.spec.robot, cell.spec.sim).close()
            seen.add(key)
    plan = SweepPlan(axes, cells, task_list)
    for cell in cells:
        plan.columns[cell.key] = config_columns(cell.config)
    return plan


def stability_limits(cfg: DictConfig) -> StabilityConfig:
    """The run's stability limits (``stability`` group), checked; ConfigError naming the key."""
    from .typed import positive, typed

    limits = typed(cfg.stability, StabilityConfig, "stability")
    for name, value in vars(limits).items():
        positive(f"stability.{name}", value)
    return limits


def provenance() -> dict[str, object]:
    try:
        project_version = version("cpg-gait-harness")
    except PackageNotFoundError:
        project_version = "unknown"
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=5, check=False
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return {"harness_version": HARNESS_VERSION, "project_version": project_version, "git_commit": commit}


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="trial", disable=not enabled, dynamic_ncols=True, file=sys.stderr)


def check_same_experiment(cfg: DictConfig, plan: SweepPlan, run_dir: Path) -> None:
    """A run directory holds one experiment: resuming it with other fixed values would mix two datasets.

    Grid axes may differ (a resumed grid can grow); every other trial parameter must be the same.
    """
    saved = run_dir / CONFIG_NAME
    if not saved.is_file():
        return
    old_cfg = OmegaConf.load(saved)
    axes = {a.key for a in plan.axes} | {a.key for a in parse_axes(old_cfg.grid.axes)}
    new, _ = config_columns(trial_config(cfg))
    old, _ = config_columns(trial_config(old_cfg))
    differ = sorted(k for k in set(new) | set(old) if k not in axes and new.get(k) != old.get(k))
    if differ:
        shown = ", ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in differ[:3])
        raise ConfigError(
            f"{run_dir} holds a run of another config ({shown}{', ...' if len(differ) > 3 else ''}); "
            "resume it with the config it was started with, or run into a new directory"
        )


def run_sweep(cfg: DictConfig, run_dir: Path | str, overrides: list[str] = ()) -> dict:
    """Run the sweep of ``cfg`` into ``run_dir`` (completing what is missing there); return its summary.

    ``overrides`` are the command line's: a fixed value for a key that an axis sweeps is refused.
    """
    run_dir = Path(run_dir)
    plan = plan_sweep(cfg)
    axis_conflicts(list(overrides), [a.key for a in plan.axes])
    check_same_experiment(cfg, plan, run_dir)
    first = plan.cells[0]
    values, types = plan.columns[first.key]
    other = sorted(stored_harness_versions(run_dir) - {HARNESS_VERSION})
    if other:
        raise StoreError(
            f"{run_dir} holds results of harness version {other[0]}, this is version {HARNESS_VERSION}: their "
            "results mean different things (sweep/identity.py says what changed); start a new run"
        )
    store = ResultStore(run_dir, run_schema(types))
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / CONFIG_NAME).write_text(OmegaConf.to_yaml(cfg, resolve=True))
    done = store.done_keys()
    todo = [t for t in plan.tasks if t.key not in done]
    cell_of = {c.key: c for c in plan.cells}
    prov = provenance()
    dt_s = float(cfg.sim.dt)
    stats = {"run": 0, "fell": 0, "error": 0, "sim_steps": 0}
    wall0 = time.perf_counter()
    bar = _progress(len(todo), bool(cfg.progress))
    by_key = {t.key: t for t in todo}
    runner = None
    try:
        with backend(cfg.backend, cfg.dask.address, int(cfg.n_jobs)) as client:
            runner = TrialRunner(n_jobs=int(cfg.n_jobs), timeout_s=float(cfg.trial_timeout_s), client=client)
            for row in runner.run(todo):
                task = by_key[row["trial_key"]]
                cell = cell_of[task.cell_key]
                cols, _ = plan.columns[cell.key]
                full = {
                    **cols,
                    **row,
                    **prov,
                    "cell_key": task.cell_key,
                    "gait": cell.config["gait"]["name"],
                    "robot": cell.spec.robot.name,
                    "controller": cell.spec.controller.name,
                    "seed": task.seed,
                    "seed_index": task.seed_index,
                }
                store.append([full])
                stats["run"] += 1
                stats["fell"] += row["status"] == "fell"
                stats["error"] += row["status"] == "error"
                stats["sim_steps"] += int(row.get("sim_steps") or 0)
                bar.set_postfix(falls=stats["fell"], errors=stats["error"], refresh=False)
                bar.update()
    finally:
        bar.close()
    wall = time.perf_counter() - wall0
    results = store.compact()
    update_latest(run_dir)
    df = load_results(run_dir)
    summary = summarize(df, plan, run_dir, wall, stats, dt_s, stability_limits(cfg))
    summary["results"] = str(results)
    summary["skipped"] = len(plan.tasks) - len(todo)
    summary["lost_workers"] = runner.lost_workers if runner else 0
    return summary


def summarize(
    df: pd.DataFrame, plan: SweepPlan, run_dir: Path, wall: float, stats: dict, dt_s: float, limits: StabilityConfig
) -> dict:
    """Counts, the best cell (:func:`sweep.selection.select_best`, as ``make best`` picks it) and the throughput."""
    axis_keys = [a.key for a in plan.axes]
    mine = df[df["cell_key"].isin({c.key for c in plan.cells})]
    best, why_none = None, "no trial ran"
    if len(mine):
        try:
            choice = select_best(mine, axis_keys, limits)
            best = {
                "cell": choice.values,
                "speed_bls": choice.speed_bls,
                "speed_mps": choice.speed_mps,
                "distance_m": choice.distance_m,
                "seeds": choice.seeds,
                "stable_cells": choice.stable_cells,
            }
        except NoStableCell as exc:
            why_none = str(exc)
    simulated = stats["sim_steps"] * dt_s
    return {
        "run_dir": str(run_dir),
        "trials": len(plan.tasks),
        "trials_run": stats["run"],
        "falls": int((mine["status"] == "fell").sum()) if len(mine) else 0,
        "errors": int((mine["status"] == "error").sum()) if len(mine) else 0,
        "cells": len(plan.cells),
        "axes": axis_keys,
        "best": best,
        "why_no_best": why_none,
        "wall_s": wall,
        "simulated_s": simulated,
        "throughput": simulated / wall if wall > 0 else math.nan,
        "body_length": str(mine["robot.body_length.definition"].iloc[0]) if len(mine) else "",
    }


def format_summary(s: dict) -> str:
    lines = [
        f"run        {s['run_dir']}",
        f"trials     {s['trials']} in {s['cells']} cells ({s['trials_run']} run now, {s['skipped']} already done)",
        f"falls      {s['falls']}    errors {s['errors']}"
        + (f"    workers lost {s['lost_workers']}" if s.get("lost_workers") else ""),
    ]
    b = s["best"]
    if b:
        where = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in b["cell"].items())
        lines.append(
            f"best       {where or 'the single cell'}: {b['speed_bls']:.3f} BL/s ({b['speed_mps']:.3f} m/s, "
            f"{b['distance_m']:.2f} m) mean of {b['seeds']} seed(s), none fell, within the stability limits "
            f"({b['stable_cells']} of {s['cells']} cells stable)"
        )
        lines.append(f"           BL = {s['body_length']}")
    else:
        lines.append(f"best       none: {s['why_no_best']}")
    lines.append(f"dataset    {s['results']}")
    if s["trials_run"]:
        lines.append(
            f"throughput {s['simulated_s']:.0f} simulated s in {s['wall_s']:.1f} wall s "
            f"= {s['throughput']:.1f} x real time"
        )
    return "\n".join(lines)


def update_latest(run_dir: Path) -> None:
    """Point ``outputs/latest`` (beside the run's date folder) at ``run_dir``, atomically."""
    outputs = _outputs_root(run_dir)
    if outputs is None:
        return
    link = outputs / "latest"
    tmp = outputs / f".latest.{os.getpid()}.{dt.datetime.now().timestamp():.6f}"
    target = os.path.relpath(run_dir.resolve(), outputs.resolve())
    os.symlink(target, tmp)
    os.replace(tmp, link)


def _outputs_root(run_dir: Path) -> Path | None:
    for parent in run_dir.resolve().parents:
        if parent.name == "outputs":
            return parent
    return None
