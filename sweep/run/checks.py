"""What every run checks before its first trial, grid or study: its directory's kind, the keys of how it runs,
that each trial can end within the timeout, and that a resume keeps the fixed values it was started with.

Each check raises a one-line :class:`sweep.config.errors.ConfigError` naming the key, what was expected and what
was found.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError
from sweep.config.schema import BACKENDS, StabilityConfig
from sweep.run.grid import Cell, Task, parse_axes, seed_offset
from sweep.run.store import CONFIG_NAME, RESULTS_DIR, config_columns
from sweep.trial.spec import trial_config

SLOWEST_STEPS_PER_S = 500.0
"""Physics steps a second that a trial is assumed to make at worst, to refuse trials that cannot finish within
trial_timeout_s: a sixth of the slowest rate measured (the Laikago on one core; the Bittle is faster), room for a
loaded or slower machine."""


def search_name(cfg: DictConfig) -> str:
    """``search.name`` of a config, ``none`` for a config without a search group (written before it existed)."""
    name = OmegaConf.select(cfg, "search.name", default="none", throw_on_missing=False)
    return "none" if name is None else str(name)


def saved_search(run_dir: Path) -> dict | None:
    """The search group saved in the run's config.yaml (None without one: no config.yaml, or a grid of old)."""
    saved = run_dir / CONFIG_NAME
    if not saved.is_file():
        return None
    data = OmegaConf.to_container(OmegaConf.load(saved), resolve=False)
    return data.get("search") or {"name": "none"}


def check_run_kind(cfg: DictConfig, run_dir: Path | str) -> None:
    """A run directory holds a grid or one study: running the other kind into it is refused, naming it."""
    saved = saved_search(Path(run_dir))
    if saved is None or not (Path(run_dir) / RESULTS_DIR).is_dir():
        return
    old, new = str(saved.get("name", "none")), search_name(cfg)
    if old == new:
        return
    if old == "none":
        raise ConfigError(
            f"search={new}: {run_dir} holds a grid run; start the study in a new directory (without resume=)"
        )
    raise ConfigError(
        f"search={new}: {run_dir} holds a search={old} study; resume it with search={old} and the search.* "
        "settings it was started with, or run into a new directory"
    )


def check_run_keys(cfg: DictConfig) -> None:
    """The keys of how a run runs (backend, n_jobs, trial_timeout_s, seed_offset, stability limits); ConfigError
    naming one."""
    if cfg.backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {cfg.backend!r}")
    if cfg.n_jobs == 0 or cfg.n_jobs < -1:
        raise ConfigError(f"n_jobs must be >= 1 or -1 (all cores), got {cfg.n_jobs!r}")
    if not (
        isinstance(cfg.trial_timeout_s, (int, float)) and math.isfinite(cfg.trial_timeout_s) and cfg.trial_timeout_s > 0
    ):
        raise ConfigError(f"trial_timeout_s must be > 0 (s), got {cfg.trial_timeout_s!r}")
    seed_offset(cfg)
    stability_limits(cfg)


def stability_limits(cfg: DictConfig) -> StabilityConfig:
    """The run's stability limits (``stability`` group), checked; ConfigError naming the key."""
    from sweep.config.typed import positive, typed

    limits = typed(cfg.stability, StabilityConfig, "stability")
    for name, value in vars(limits).items():
        positive(f"stability.{name}", value)
    return limits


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


def check_same_config(cfg: DictConfig, axis_keys: Iterable[str], run_dir: Path) -> DictConfig | None:
    """A run directory holds one experiment: resuming it with other fixed values would mix two datasets.

    The keys this run sweeps (``axis_keys``) and those the saved run swept (its ``grid.axes``) may differ; every
    other trial parameter must be the same. Returns the config saved in the run directory (None in a new one).
    """
    saved = run_dir / CONFIG_NAME
    if not saved.is_file():
        return None
    old_cfg = OmegaConf.load(saved)
    swept = set(axis_keys) | {a.key for a in parse_axes(old_cfg.grid.axes)}
    new, _ = config_columns(trial_config(cfg))
    old, _ = config_columns(trial_config(old_cfg))
    differ = sorted(k for k in set(new) | set(old) if k not in swept and new.get(k) != old.get(k))
    if differ:
        shown = ", ".join(f"{k}: {old.get(k)!r} there, {new.get(k)!r} now" for k in differ[:3])
        raise ConfigError(
            f"{run_dir} holds a run of another config ({shown}{', ...' if len(differ) > 3 else ''}); "
            "resume it with the config it was started with, or run into a new directory"
        )
    return old_cfg


def check_same_inputs(planned: Iterable[Task], stored: Iterable[tuple[str, str, int]], run_dir: Path) -> None:
    """A resume whose trials read other files than the stored trials of the same cell and seed index is refused,
    as another config is: their keys differ only by what :func:`sweep.run.grid.model_key` holds (the URDF's bytes,
    the engine's release, a user's skill table), and running them would put two results in one cell.

    ``stored``: (trial key, cell key, seed index) of the stored rows the plan does not hold.
    """
    by_trial = {(t.cell_key, t.seed_index): t for t in planned}
    for key, cell, index in stored:
        task = by_trial.get((cell, index))
        if task is None or task.key == key:
            continue
        raise ConfigError(
            f"{run_dir} holds trials of this config run on other inputs (cell {cell}, seed index {index}: trial "
            f"{key} there, {task.key} now): {changed_inputs(task)} changed since; resume it with the files it was "
            "started with, or run into a new directory"
        )


def changed_inputs(task: Task) -> str:
    """The files a trial reads beyond its config, as a user names them."""
    skill = getattr(task.spec.controller.spec, "skill", None)
    user = "" if skill is None or getattr(skill, "shipped", True) else f"the skill file {skill.source}, "
    return f"{user}the robot's URDF ({task.spec.robot.urdf}) or the engine's release"
