"""A grid run: every cell and trial of ``grid.axes`` checked before the first trial, what is missing run.

The steps every run shares (the backend, the lock, the store, config.yaml, the progress bar, the summary) are
:class:`sweep.run.session.RunSession`'s; a grid makes its trials from the cartesian product of its axes and saves,
as its config's grid, the union of the axes of every sweep into the directory, so that it describes every row.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError
from sweep.run.checks import check_same_config, check_same_inputs, fits_in_timeout, search_name
from sweep.run.grid import Axis, Cell, Task, axis_conflicts, in_cell, nested_axes, parse_axes, tasks
from sweep.run.runner.loky import measure_in_worker
from sweep.run.session import RunSession
from sweep.run.store import CONFIG_NAME, config_columns
from sweep.run.tables import prefetch
from sweep.trial.perturb import check_terrain
from sweep.trial.spec import trial_config


@dataclass
class SweepPlan:
    """A checked sweep: its axes, cells and trials."""

    axes: list[Axis]
    cells: list[Cell]
    tasks: list[Task]


def plan_sweep(cfg: DictConfig, measure: Callable[..., float] | None = None) -> SweepPlan:
    """Validate every cell before the first trial; build each robot's world once (``measure(robot, sim)``, its
    body length in m; by default :func:`sweep.trial.world.measure_body`, here) to check its joints and the floor's
    size."""
    from sweep.trial.model import world_key

    if measure is None:
        from sweep.trial.world import measure_body as measure  # the engine, in this process
    axes, cells, task_list = tasks(cfg)
    for cell in cells:
        fits_in_timeout(cell, float(cfg.trial_timeout_s))
    lengths: dict[str, float] = {}  # world key -> body length (m), measured from the model
    one_world = not any(a.key.split(".", 1)[0] in ("robot", "sim") for a in axes)  # every cell: the base's world
    for cell in cells:
        key = "" if one_world else world_key(cell.spec.robot, cell.spec.sim)
        if key not in lengths:  # joint and link names, URDF path: checked by building the world once
            lengths[key] = measure(cell.spec.robot, cell.spec.sim)
        try:
            check_terrain(cell.spec.perturb, lengths[key])  # the floor's size needs the body length
        except ConfigError as exc:
            raise in_cell(exc, cell.values) from None
    return SweepPlan(axes, cells, task_list)


def _one_local_worker(cfg: DictConfig) -> bool:
    """A local ``n_jobs=1`` run (loky): its one worker, started early, can build the world it will use."""
    return int(cfg.n_jobs) == 1 and str(cfg.get("backend", "loky")) == "loky"


def check_same_experiment(cfg: DictConfig, plan: SweepPlan, run_dir: Path) -> dict:
    """The config to save as the run's ``config.yaml`` (plain data), once a resume is checked to keep its fixed
    values (:func:`sweep.run.checks.check_same_config`): ``cfg`` with, as its grid, the union of the axes saved
    there and this sweep's (a resumed grid can grow, or be resumed by its original command)."""
    to_save = OmegaConf.to_container(cfg, resolve=True)
    old_cfg = check_same_config(cfg, [a.key for a in plan.axes], run_dir)
    if old_cfg is None:
        return to_save
    new, _ = config_columns(trial_config(cfg))
    old, _ = config_columns(trial_config(old_cfg))
    to_save["grid"]["axes"] = nested_axes(union_axes(parse_axes(old_cfg.grid.axes), plan.axes, old, new))
    return to_save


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


def run_grid(
    cfg: DictConfig, run_dir: Path | str, overrides: list[str] = (), say: Callable[[str], None] | None = None
) -> dict:
    """Run the grid of ``cfg`` into ``run_dir`` (completing what is missing there); return its summary.

    ``overrides`` are the command line's: a fixed value for a key that an axis sweeps is refused. ``say`` prints
    a line for the user (stderr, above the progress bar, by default). A study (``search=``) is
    :func:`sweep.run.search.run_search`'s; :func:`sweep.cli.run_sweep` runs either, as the command line does.
    """
    if search_name(cfg) != "none":
        raise ConfigError(f"search={search_name(cfg)}: run_grid runs a grid; run the study with run_search")
    session = RunSession(cfg, run_dir, say)
    in_worker = functools.partial(measure_in_worker, timeout_s=float(cfg.trial_timeout_s))
    one_worker = _one_local_worker(cfg)
    if one_worker:
        prefetch()  # the store's and the summary's libraries load while this process waits for its worker's world
    plan = plan_sweep(cfg, in_worker if one_worker else None)
    axis_conflicts(list(overrides), [a.key for a in plan.axes])
    saved = session.run_dir / CONFIG_NAME
    resumed = saved.is_file()
    to_save = check_same_experiment(cfg, plan, session.run_dir)
    _, types = config_columns(plan.cells[0].config)
    cell_of = {c.key: c for c in plan.cells}
    with session.open(types, to_save) as store:
        grid_now = parse_axes(to_save["grid"]["axes"])
        if resumed and grid_now != plan.axes:
            session.say(
                f"{saved} keeps the union of this run's grids (so that it describes every row): "
                + "; ".join(f"{a.key}: {len(a.values)} values" for a in grid_now)
            )
        stored = store.stored_keys()
        unplanned = stored - {t.key for t in plan.tasks}
        if unplanned:  # an edited input file makes other keys for the same cells and seeds
            check_same_inputs(plan.tasks, store.stored_trials(unplanned), session.run_dir)
        done = store.done_keys(retry_errors=bool(cfg.retry_errors))
        todo = [t for t in plan.tasks if t.key not in done]
        with session.progress(len(todo)) as bar:
            for _ in session.run([(t, cell_of[t.cell_key]) for t in todo], bar):
                pass
        done = store.done_keys()
        missing = sum(t.key not in done for t in plan.tasks)  # a worker lost, or no worker left to run it
    summary = session.summary([a.key for a in plan.axes], [c.key for c in plan.cells], len(plan.tasks))
    summary.update(
        skipped=len(plan.tasks) - len(todo),
        retried=sum(t.key in stored for t in todo),
        missing=missing,
        seeds_planned=int(cfg.seeds),
    )
    return summary
