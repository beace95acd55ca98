"""A sweep from start to summary: check every input, run what is missing, store rows as they finish, summarise."""

from __future__ import annotations

import datetime as dt
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError, StoreError
from sweep.config.identity import HARNESS_VERSION
from sweep.config.schema import BACKENDS, StabilityConfig
from sweep.run.grid import Axis, Cell, Task, axis_conflicts, parse_axes, tasks
from sweep.run.runner import TrialRunner, backend
from sweep.run.selection import NoStableCell, select_best
from sweep.run.store import (
    CONFIG_NAME,
    ResultStore,
    config_columns,
    load_results,
    run_lock,
    run_schema,
    set_aside_damaged,
    stored_harness_versions,
)
from sweep.trial.row import new_tally, stored_row, tally
from sweep.trial.spec import trial_config

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SLOWEST_STEPS_PER_S = 500.0
"""Physics steps a second that a trial is assumed to make at worst, to refuse trials that cannot finish within
trial_timeout_s: a sixth of the slowest rate measured (3300 steps/s, the Laikago on one core of a 2-core
laptop; the Bittle makes 10500), room for a loaded or slower machine."""


@dataclass
class SweepPlan:
    """A checked sweep: its axes, cells and trials, and each cell's config columns."""

    axes: list[Axis]
    cells: list[Cell]
    tasks: list[Task]
    columns: dict[str, dict] = field(default_factory=dict)  # cell key -> config columns


def plan_sweep(cfg: DictConfig) -> SweepPlan:
    """Validate every key and every cell before the first trial; load each robot once to check its joints."""
    from sweep.trial.model import model_fingerprint, world_key
    from sweep.trial.world import World

    check_run_keys(cfg)
    axes, cells, task_list = tasks(cfg, model_fingerprint)
    for cell in cells:
        fits_in_timeout(cell, float(cfg.trial_timeout_s))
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


def check_run_keys(cfg: DictConfig) -> None:
    """The keys of how a run runs (backend, n_jobs, trial_timeout_s, stability limits); ConfigError naming one."""
    if cfg.backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {cfg.backend!r}")
    if cfg.n_jobs == 0 or cfg.n_jobs < -1:
        raise ConfigError(f"n_jobs must be >= 1 or -1 (all cores), got {cfg.n_jobs!r}")
    if not (
        isinstance(cfg.trial_timeout_s, (int, float)) and math.isfinite(cfg.trial_timeout_s) and cfg.trial_timeout_s > 0
    ):
        raise ConfigError(f"trial_timeout_s must be > 0 (s), got {cfg.trial_timeout_s!r}")
    stability_limits(cfg)


def fits_in_timeout(cell: Cell, timeout_s: float) -> None:
    """ConfigError unless the cell's trial can end within ``timeout_s`` at :data:`SLOWEST_STEPS_PER_S`.

    A longer trial would only end as a timeout after ``timeout_s`` of work, as if its worker had been lost.
    """
    trial, dt_s = cell.spec.trial, cell.spec.sim.dt
    steps = (trial.settle_s + trial.duration_s) / dt_s
    longest = timeout_s * SLOWEST_STEPS_PER_S * dt_s - trial.settle_s
    if steps / SLOWEST_STEPS_PER_S > timeout_s:
        where = ", ".join(f"{k}={v!r}" for k, v in cell.values.items())
        raise ConfigError(
            f"trial.duration_s must be at most {longest:.6g} s with trial_timeout_s={timeout_s:g} "
            f"(settle + duration = {steps:.3g} steps of sim.dt={dt_s:g} s, at {SLOWEST_STEPS_PER_S:g} steps/s, the "
            f"slowest rate the harness assumes, take longer than the timeout), got {trial.duration_s:g}"
            f"{f' (in grid cell {where})' if where else ''}; shorten it or raise trial_timeout_s"
        )


def stability_limits(cfg: DictConfig) -> StabilityConfig:
    """The run's stability limits (``stability`` group), checked; ConfigError naming the key."""
    from sweep.config.typed import positive, typed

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


def progress_bar(total: int, enabled: bool):
    """The trials' progress bar on stderr (a context manager: it closes on the way out, however the run ends)."""
    from tqdm import tqdm

    return tqdm(total=total, unit="trial", disable=not enabled, dynamic_ncols=True, file=sys.stderr)


def _tell(message: str) -> None:
    """A line for the user on stderr, above the progress bar."""
    from tqdm import tqdm

    tqdm.write(message, file=sys.stderr)


def check_same_experiment(cfg: DictConfig, plan: SweepPlan, run_dir: Path) -> dict:
    """A run directory holds one experiment: resuming it with other fixed values would mix two datasets.

    Grid axes may differ (a resumed grid can grow, or be resumed by its original command); every other trial
    parameter must be the same. Returns the config to save as the run's ``config.yaml`` (plain data): ``cfg``
    with, as its grid, the union of the axes saved there and this sweep's, so that it describes every row.
    """
    saved_cfg = OmegaConf.to_container(cfg, resolve=True)
    saved = run_dir / CONFIG_NAME
    if not saved.is_file():
        return saved_cfg
    old_cfg = OmegaConf.load(saved)
    old_axes = parse_axes(old_cfg.grid.axes)
    axes = {a.key for a in plan.axes} | {a.key for a in old_axes}
    new, _ = config_columns(trial_config(cfg))
    old, _ = config_columns(trial_config(old_cfg))
    differ = sorted(k for k in set(new) | set(old) if k not in axes and new.get(k) != old.get(k))
    if differ:
        shown = ", ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in differ[:3])
        raise ConfigError(
            f"{run_dir} holds a run of another config ({shown}{', ...' if len(differ) > 3 else ''}); "
            "resume it with the config it was started with, or run into a new directory"
        )
    saved_cfg["grid"]["axes"] = nested_axes(union_axes(old_axes, plan.axes, old, new))
    return saved_cfg


def union_axes(old_axes: list[Axis], new_axes: list[Axis], old: dict, new: dict) -> list[Axis]:
    """The axes of both grids, each with the values of both (in order: the old ones first).

    A key that is an axis of one grid only takes, from the other, the fixed value its rows were run with.
    """
    old_by, new_by = {a.key: a.values for a in old_axes}, {a.key: a.values for a in new_axes}
    out = []
    for key in [*old_by, *(k for k in new_by if k not in old_by)]:
        values: list = []
        for v in [*old_by.get(key, (old.get(key),)), *new_by.get(key, (new.get(key),))]:
            if v not in values:
                values.append(v)
        out.append(Axis(key, tuple(values)))
    return out


def nested_axes(axes: list[Axis]) -> dict:
    """``grid.axes`` as written in a config: nested keys, lists of values."""
    out: dict = {}
    for axis in axes:
        *path, leaf = axis.key.split(".")
        node = out
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = list(axis.values)
    return out


def open_store(run_dir: Path, types: dict, tell: Callable[[str], None]) -> tuple[ResultStore, list]:
    """The run's store, once unreadable files are set aside (said with ``tell``) and the harness version checked.

    Returns the store and the (file, where, why) of each file set aside. Take :func:`sweep.run.store.run_lock` first.
    """
    set_aside = set_aside_damaged(run_dir)
    for path, dest, why in set_aside:
        tell(f"set aside {path} ({why}) as {dest}: its trials run again")
    other = sorted(stored_harness_versions(run_dir) - {HARNESS_VERSION})
    if other:
        raise StoreError(
            f"{run_dir} holds results of harness version {other[0]}, this is version {HARNESS_VERSION}: their "
            "results mean different things (sweep/config/identity.py says what changed); start a new run"
        )
    return ResultStore(run_dir, run_schema(types)), set_aside


def run_sweep(
    cfg: DictConfig, run_dir: Path | str, overrides: list[str] = (), say: Callable[[str], None] | None = None
) -> dict:
    """Run the sweep of ``cfg`` into ``run_dir`` (completing what is missing there); return its summary.

    ``overrides`` are the command line's: a fixed value for a key that an axis sweeps is refused. The backend
    is reached before anything is written (a refused cluster leaves no folder); the run directory is locked
    while the sweep writes it. ``say`` prints a line for the user (stderr, above the progress bar, by default).
    """
    from sweep.run.search import check_run_kind, run_search, search_name

    run_dir = Path(run_dir)
    check_run_kind(cfg, run_dir)  # a grid into a study's directory, or a study into a grid's, is refused
    if search_name(cfg) != "none":
        return run_search(cfg, run_dir, overrides, say or _tell)
    plan = plan_sweep(cfg)
    axis_conflicts(list(overrides), [a.key for a in plan.axes])
    to_save = check_same_experiment(cfg, plan, run_dir)
    first = plan.cells[0]
    _, types = plan.columns[first.key]
    cell_of = {c.key: c for c in plan.cells}
    prov = provenance()
    dt_s = float(cfg.sim.dt)
    stats = new_tally()
    runner = None
    retried = 0
    with (
        backend(cfg.backend, cfg.dask.address, int(cfg.n_jobs), bool(cfg.wait_for_workers)) as client,
        run_lock(run_dir),
    ):
        tell = say or _tell
        store, set_aside = open_store(run_dir, types, tell)
        saved = run_dir / CONFIG_NAME
        old_axes = parse_axes(OmegaConf.load(saved).grid.axes) if saved.is_file() else None
        tmp = saved.with_name(f".{CONFIG_NAME}.tmp")
        tmp.write_text(OmegaConf.to_yaml(OmegaConf.create(to_save)))
        os.replace(tmp, saved)
        grid_now = parse_axes(to_save["grid"]["axes"])
        if old_axes is not None and grid_now != plan.axes:
            tell(
                f"{saved} keeps the union of this run's grids (so that it describes every row): "
                + "; ".join(f"{a.key}: {len(a.values)} values" for a in grid_now)
            )
        stored = store.stored_keys()
        done = store.done_keys(retry_errors=bool(cfg.retry_errors))
        todo = [t for t in plan.tasks if t.key not in done]
        retried = sum(t.key in stored for t in todo)
        by_key = {t.key: t for t in todo}
        wall0 = time.perf_counter()
        with progress_bar(len(todo), bool(cfg.progress)) as bar:
            runner = TrialRunner.for_sweep(cfg, client, say=tell)
            for row in runner.run(todo):
                task = by_key[row["trial_key"]]
                cell = cell_of[task.cell_key]
                cols, _ = plan.columns[cell.key]
                store.append([stored_row(row, cell, task, cols, prov)])
                tally(stats, row, bar)
        wall = time.perf_counter() - wall0
        results = store.compact()
    update_latest(run_dir)
    df = load_results(run_dir)
    summary = summarize(df, plan, run_dir, wall, stats, dt_s, stability_limits(cfg))
    summary["results"] = str(results)
    summary["skipped"] = len(plan.tasks) - len(todo)
    summary["retried"] = retried
    summary["lost_workers"] = runner.lost_workers if runner else 0
    summary["stranded"] = runner.stranded if runner else 0
    summary["set_aside"] = [str(dest) for _, dest, _ in set_aside]
    return summary


def summarize(
    df: pd.DataFrame, plan: SweepPlan, run_dir: Path, wall: float, stats: dict, dt_s: float, limits: StabilityConfig
) -> dict:
    """Counts, the best cell (:func:`sweep.run.selection.select_best`, as ``make best`` picks it) and the throughput."""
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
        f"trials     {s['trials']} in {s['cells']} cells ({s['trials_run']} run now"
        + (f", {s['retried']} of them retried" if s.get("retried") else "")
        + f", {s['skipped']} already done)",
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
    if s.get("search"):
        from sweep.run.search import format_search

        lines.append(format_search(s["search"]))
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
