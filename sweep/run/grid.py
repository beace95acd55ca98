"""Grids: axes over dotted config keys, expanded to cells (cartesian product) and trials (cells x seeds).

An axis is a leaf of ``grid.axes`` given as a list of values, or as a range (stop included) spelled
``"start:stop:step"`` or ``{start: .., stop: .., step: ..}``. The shipped grids use the string form, which a
command-line override can replace by a list or another range (Hydra cannot merge a list into a mapping).
Nested keys spell the dotted config key: ``axes: {cpg: {omega_swing: [2, 3]}}`` sweeps ``cpg.omega_swing``.
Every cell's config is checked once (types by the schema, ranges by :func:`sweep.trial.spec.trial_spec`) before any
trial; the workers receive the checked spec. The number of cells is counted from the axes before any is built.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from sweep.config.compose import gait_coupling, options
from sweep.config.errors import ConfigError, first_line
from sweep.config.identity import CellText, SharedTexts, cell_text, cell_trials
from sweep.config.schema import TRIAL_GROUPS
from sweep.trial.controllers import check_reaches, inputs_key
from sweep.trial.model import model_fingerprint
from sweep.trial.spec import TrialSpec, trial_config, trial_spec

RANGE_KEYS = frozenset({"start", "stop", "step"})
MAX_TRIALS = 1_000_000


@dataclass(frozen=True)
class Axis:
    key: str  # dotted config key, e.g. "cpg.omega_stance"
    values: tuple[Any, ...]


@dataclass(frozen=True)
class Cell:
    index: int
    values: dict[str, Any]  # axis key -> value of this cell
    config: dict[str, Any]  # the cell's trial config (the groups in TRIAL_GROUPS), plain data
    key: str  # stable hash of the cell's trial config
    spec: TrialSpec  # the same, typed and checked


def in_cell(exc: Exception, values: dict[str, Any]) -> ConfigError:
    """A refusal of one grid cell, saying which (``key=value, ...``), or as it is for a grid of one cell."""
    where = ", ".join(f"{k}={v!r}" for k, v in values.items())
    return ConfigError(f"{exc} (in grid cell {where})" if where else str(exc))


@dataclass(frozen=True)
class Task:
    """One trial to run: plain, picklable data."""

    key: str  # trial_key
    cell_key: str
    cell_index: int
    seed_index: int
    seed: int
    spec: TrialSpec  # the cell's checked spec: a worker runs it without checking again


def expand_range(key: str, spec: dict) -> tuple[float, ...]:
    """Values start, start + step, ... up to stop included (within 1e-9 of a step), rounded to 12 decimals."""
    start, stop, step = (spec[k] for k in ("start", "stop", "step"))
    for name, v in (("start", start), ("stop", stop), ("step", step)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"grid.axes.{key}.{name} must be a number, got {v!r}")
    if step <= 0:
        raise ConfigError(f"grid.axes.{key}.step must be > 0, got {step!r}")
    if stop < start:
        raise ConfigError(f"grid.axes.{key}.stop must be >= start ({start!r}), got {stop!r}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    return tuple(round(start + i * step, 12) for i in range(n))


def parse_axes(axes: DictConfig | dict) -> list[Axis]:
    """Flatten ``grid.axes`` to a list of axes with dotted keys, in the order written."""
    data = OmegaConf.to_container(axes, resolve=True) if isinstance(axes, DictConfig) else dict(axes)
    out: list[Axis] = []

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, dict) and set(node) == RANGE_KEYS:
            out.append(Axis(prefix, expand_range(prefix, node)))
        elif isinstance(node, dict):
            if not node:
                if prefix:
                    raise ConfigError(f"grid.axes.{prefix} must hold values, got an empty mapping")
                return
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(node, str) and ":" in node:
            if node.count(":") != 2:
                raise ConfigError(
                    f"grid.axes.{prefix} must be a list, a range start:stop:step (three numbers) or "
                    f"{{start: .., stop: .., step: ..}}, got {node!r}"
                )
            parts = node.split(":")
            try:
                start, stop, step = (float(p) for p in parts)
            except ValueError:
                raise ConfigError(f"grid.axes.{prefix} must be start:stop:step numbers, got {node!r}") from None
            out.append(Axis(prefix, expand_range(prefix, {"start": start, "stop": stop, "step": step})))
        elif isinstance(node, list):
            if not node:
                raise ConfigError(f"grid.axes.{prefix} must list at least one value, got []")
            if any(isinstance(v, (list, dict)) for v in node):
                raise ConfigError(f"grid.axes.{prefix} must list scalar values, got {node!r}")
            out.append(Axis(prefix, tuple(node)))
        else:
            out.append(Axis(prefix, (node,)))

    walk("", data)
    return out


def nested_axes(axes: list[Axis]) -> dict:
    """``grid.axes`` as a config writes them (the inverse of :func:`parse_axes`): nested keys, lists of values."""
    out: dict = {}
    for axis in axes:
        *path, leaf = axis.key.split(".")
        node = out
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = list(axis.values)
    return out


def set_key(cfg: DictConfig, key: str, value: Any) -> None:
    """Set the dotted trial key ``key`` of ``cfg`` to ``value``, checked by the schema; ConfigError naming it."""
    group = key.split(".", 1)[0]
    if group not in TRIAL_GROUPS or "." not in key:
        raise ConfigError(f"grid.axes.{key} must be a key inside one of {', '.join(TRIAL_GROUPS)}, got {key!r}")
    try:
        node = OmegaConf.select(cfg, key, throw_on_missing=False, default=KeyError)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"grid.axes.{key}: {first_line(exc)}") from None
    if node is KeyError:
        raise ConfigError(f"grid.axes.{key} must name an existing config key, got {key!r} (no such key)")
    if isinstance(node, (DictConfig, ListConfig)):
        raise ConfigError(f"grid.axes.{key} must name a scalar config key, got a {type(node).__name__}")
    try:
        OmegaConf.update(cfg, key, value, merge=False)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"grid.axes.{key}: value {value!r}: {first_line(exc)}") from None


def set_value(trial_cfg: dict[str, Any], key: str, value: Any, where: str = "grid.axes") -> None:
    """Set the dotted key ``key`` of a plain trial config to ``value``; ConfigError unless it names a scalar key.

    The value's type and range are checked afterwards, with the whole cell, by :func:`sweep.trial.spec.trial_spec`.
    """
    group, _, rest = key.partition(".")
    if group not in TRIAL_GROUPS or not rest:
        raise ConfigError(f"{where}.{key} must be a key inside one of {', '.join(TRIAL_GROUPS)}, got {key!r}")
    node = trial_cfg[group]
    *path, leaf = rest.split(".")
    for part in path:
        node = node.get(part) if isinstance(node, dict) else None
    if not isinstance(node, dict) or leaf not in node:
        raise ConfigError(f"{where}.{key} must name an existing config key, got {key!r} (no such key)")
    if isinstance(node[leaf], (dict, list)):
        raise ConfigError(f"{where}.{key} must name a scalar config key, got a {type(node[leaf]).__name__}")
    node[leaf] = value
    if key == "gait.name":  # a gait is its coupling: choosing one by name switches the whole gait
        gaits = options("gait")
        if value not in gaits:
            raise ConfigError(f"{where}.gait.name must be one of {', '.join(gaits)} (conf/gait/), got {value!r}")
        node["coupling"] = gait_coupling(value).tolist()


def count_cells(axes: list[Axis]) -> int:
    """Cells of a grid with these axes (the product of their lengths), counted without building any."""
    return math.prod(len(a.values) for a in axes)


def cells(cfg: DictConfig, seeds: int = 1) -> tuple[list[Axis], list[Cell]]:
    """The grid's axes and its cells, each with a checked config (ConfigError naming the key otherwise).

    A grid of more than MAX_TRIALS trials (``seeds`` per cell) is refused before any cell is built.
    """
    axes, out, _ = _cells(cfg, seeds)
    return axes, out


def _cells(cfg: DictConfig, seeds: int) -> tuple[list[Axis], list[Cell], list[CellText]]:
    """:func:`cells`, and the texts each cell's trial keys are made from (:func:`sweep.config.identity.cell_text`).

    A cell's groups that no axis sets are the fixed config's own objects: they are typed and range-checked once,
    with the fixed config, and only the groups an axis sets are checked again with each cell, with every relation
    between groups (:func:`sweep.trial.spec.trial_spec` ``like=``).
    """
    axes = parse_axes(cfg.grid.axes)
    n_cells = count_cells(axes)
    if n_cells * seeds > MAX_TRIALS:
        sizes = " x ".join(str(len(a.values)) for a in axes)
        raise ConfigError(
            f"grid must have at most {MAX_TRIALS} trials, got {n_cells * seeds} ({sizes} cells x {seeds} seeds)"
        )
    base = trial_config(cfg)
    base_spec = trial_spec(base)  # every fixed value is checked too, even one that an axis then replaces
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"grid.axes must name each key once, got {keys}")
    out, texts = [], []
    shared = SharedTexts(base)
    moved = {k.split(".", 1)[0] for k in keys}  # groups an axis sets: copied for each cell, the others shared
    for i, combo in enumerate(itertools.product(*(a.values for a in axes))):
        cell_cfg = {g: _copied(v) if g in moved else v for g, v in base.items()}
        values = dict(zip(keys, combo, strict=True))
        try:
            for key, value in values.items():
                set_value(cell_cfg, key, value)
            spec = trial_spec(cell_cfg, like=(base, base_spec))  # the groups it shares with base: checked above
            check_reaches(keys, spec.controller.name, "grid.axes")
        except ConfigError as exc:
            raise in_cell(exc, values) from None
        texts.append(cell_text(cell_cfg, shared))
        out.append(Cell(i, values, cell_cfg, texts[-1].key, spec))
    return axes, out, texts


def _copied(data: Any) -> Any:
    """A copy of plain config data (mappings, lists, scalars): ``copy.deepcopy`` without its memo, for 10^4 cells."""
    if isinstance(data, dict):
        return {k: _copied(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_copied(v) for v in data]
    return data


def seed_offset(cfg: DictConfig) -> int:
    """``seed_offset``, the index of each cell's first seed, checked: an integer >= 0 (0 for a config saved before
    the key existed); ConfigError naming it otherwise."""
    offset = OmegaConf.select(cfg, "seed_offset", default=0)
    if isinstance(offset, bool) or not isinstance(offset, int) or offset < 0:
        raise ConfigError(f"seed_offset must be an integer >= 0 (the index of each cell's first seed), got {offset!r}")
    return offset


def tasks(cfg: DictConfig) -> tuple[list[Axis], list[Cell], list[Task]]:
    """Axes, cells and the trials of the sweep: ``seeds`` per cell, each seed derived from the cell and its index
    (``seed_offset`` .. ``seed_offset + seeds - 1``)."""
    seeds = cfg.seeds
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigError(f"seeds must be an integer >= 1, got {seeds!r}")
    first = seed_offset(cfg)
    axes, cell_list, texts = _cells(cfg, seeds)
    out = []
    one_model = not any(a.key.split(".", 1)[0] in ("robot", "controller") for a in axes)  # the same in every cell
    model = ""
    for cell, text in zip(cell_list, texts, strict=True):
        if not one_model or not model:  # ConfigError if no URDF
            model = model_key(cell.spec)
        out += cell_tasks(cell, range(first, first + seeds), model, text)
    return axes, cell_list, out


def model_key(spec: TrialSpec) -> str:
    """What a trial's key holds beyond its config: the model's fingerprint (URDF bytes, engine release) and what
    its controller reads from files (:func:`sweep.trial.controllers.inputs_key`); ConfigError if no URDF."""
    return model_fingerprint(spec.robot) + inputs_key(spec.controller)


def cell_tasks(cell: Cell, seed_indices: range, model: str, text: CellText | None = None) -> list[Task]:
    """The trials of ``cell``, one a seed index, each with its seed and trial key: the one recipe of a trial's
    key (:func:`sweep.config.identity.cell_trials`) for grids, searches and resumes alike.

    ``model`` is :func:`model_key` of the cell's spec; ``text``, the cell's :func:`sweep.config.identity.cell_text`
    if already made.
    """
    _, trials = cell_trials(text if text is not None else cell.config, seed_indices, model)
    return [
        Task(key, cell.key, cell.index, s, seed, cell.spec) for s, (seed, key) in zip(seed_indices, trials, strict=True)
    ]


def axis_conflicts(argv: list[str], axis_keys: list[str]) -> None:
    """A fixed value given for a key that a grid axis sweeps would be silently replaced: refuse it."""
    for arg in argv:
        if "=" not in arg or arg.startswith("-"):
            continue
        key, value = arg.split("=", 1)
        key = key.lstrip("+")
        if key in axis_keys:
            raise ConfigError(
                f"{key}={value} would be replaced by the grid's axis over {key}: to run that value, use "
                f"grid=none {key}={value}, or grid.axes.{key}=[{value}]"
            )
