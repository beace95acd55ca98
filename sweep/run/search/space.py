"""The ``search`` group checked: the space (:class:`Param` ranges and choices over config keys) and the settings.

Every key of ``search.space`` is checked against the trial config's scalar keys (a typo gets the nearest keys),
its range or choices against its schema type, and every end of a range and every choice against the trial
checks, before any trial; errors name the key, what was expected and what was found.
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pyarrow as pa
from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError
from sweep.config.schema import OBJECTIVES, SAMPLERS
from sweep.run.checks import fits_in_timeout
from sweep.run.grid import Cell, seed_offset, set_value
from sweep.run.store import config_columns
from sweep.trial.spec import TrialSpec, trial_spec

RANGE_KEYS = frozenset({"low", "high", "log"})


MAX_CHECKED_INTS = 1000
"""An int range of at most this many values is checked at every value before the study (each check is a config
check, about a millisecond); a wider one at its ends."""


@dataclass(frozen=True)
class Param:
    """One searched key: a range (kind float or int, maybe on a log scale) or a list of choices."""

    key: str  # dotted config key
    kind: str  # float | int | choice
    low: float | int | None = None
    high: float | int | None = None
    log: bool = False
    choices: tuple = ()

    def distribution(self):
        """The key's Optuna distribution."""
        from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

        if self.kind == "choice":
            return CategoricalDistribution(list(self.choices))
        if self.kind == "int":
            return IntDistribution(int(self.low), int(self.high), log=self.log)
        return FloatDistribution(float(self.low), float(self.high), log=self.log)

    def described(self) -> Any:
        """As written in a config (for config.yaml, the study's attributes and messages)."""
        if self.kind == "choice":
            return list(self.choices)
        return {"low": self.low, "high": self.high, "log": self.log}

    def axis_values(self) -> list:
        """As a grid axis in the run's config.yaml, which analysis reads: the ends of a range, or the choices."""
        return list(self.choices) if self.kind == "choice" else [self.low, self.high]

    def extremes(self) -> list[tuple[str, Any]]:
        """(where, value) of every value a check must accept: both ends of a float range, every choice, every
        integer of an int range up to MAX_CHECKED_INTS of them (a rule may refuse 6 and take 4 and 8)."""
        if self.kind == "choice":
            return [(f"[{i}]", v) for i, v in enumerate(self.choices)]
        if self.kind == "int" and int(self.high) - int(self.low) < MAX_CHECKED_INTS:
            inner = [(f" (inside {self.low}..{self.high})", v) for v in range(int(self.low) + 1, int(self.high))]
            return [(".low", self.low), *inner, (".high", self.high)]
        return [(".low", self.low), (".high", self.high)]


@dataclass
class Settings:
    """A checked ``search`` group."""

    name: str
    params: list[Param]
    budget: int  # finished study trials to reach
    seed: int
    batch: int  # points asked at a time
    objective: str
    speed_floor_bls: float  # BL/s
    seeds: int  # trials (seeds) of a point
    seed_offset: int = 0  # index of a point's first seed

    @property
    def direction(self) -> str:
        return "maximize" if self.objective == "speed" else "minimize"

    def identity(self) -> dict[str, Any]:
        """What the study is (:data:`sweep.run.search.study.IDENTITY`), as its attributes keep it."""
        return {
            "name": self.name,
            "space": {p.key: p.described() for p in self.params},
            "seed": self.seed,
            "objective": self.objective,
            "speed_floor_bls": self.speed_floor_bls if self.objective == "cot" else None,
            "seeds": self.seeds,
            # absent at 0, so that a study started before the key existed keeps its identity
            "seed_offset": self.seed_offset or None,
        }


def flat_keys(trial_cfg: dict[str, Any]) -> dict[str, Any]:
    """Every scalar key of a plain trial config -> its value (lists and mappings are not searchable)."""
    out: dict[str, Any] = {}

    def walk(prefix: str, node: Any) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif not isinstance(node, list):
            out[prefix] = node

    walk("", trial_cfg)
    return out


def not_a_key(key: str, known: list[str], where: str = "search.space.") -> ConfigError:
    """The one-line error for a searched key that is not a scalar config key, with the nearest keys."""
    near = difflib.get_close_matches(key, known, n=3, cutoff=0.6)
    hint = f" (did you mean {' or '.join(near)}?)" if near else " (a scalar key of a trial group, e.g. cpg.gamma)"
    return ConfigError(f"{where}{key} is not a config key{hint}")


def parse_space(space: Any, base: dict[str, Any]) -> list[Param]:
    """``search.space`` as parameters, in the order written; ConfigError naming the key otherwise.

    A leaf is a mapping of ``low``, ``high`` (and ``log``) or a list of choices; nested mappings spell the
    dotted key. The key's schema type decides: a float key takes a range, an int key a range of integers, a
    bool or string key a list.
    """
    data = OmegaConf.to_container(space, resolve=True) if isinstance(space, DictConfig) else space
    if not isinstance(data, dict) or not data:
        raise ConfigError(f"search.space must map config keys to {{low, high, log}} or a list, got {data!r}")
    _, types_ = config_columns(base)
    scalars = sorted(flat_keys(base))
    out: list[Param] = []

    def walk(prefix: str, node: Any) -> None:
        where = f"search.space.{prefix}"
        if isinstance(node, dict) and node and (set(node) & {"low", "high"} or set(node) <= RANGE_KEYS):
            out.append(range_param(prefix, node, types_.get(prefix), scalars))
        elif isinstance(node, dict) and node:
            for k, v in node.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        elif isinstance(node, list):
            out.append(choice_param(prefix, node, types_.get(prefix), scalars))
        else:
            raise ConfigError(f"{where} must be {{low: .., high: .., log: ..}} or a list of choices, got {node!r}")

    walk("", data)
    return out


def _known(key: str, scalars: list[str]) -> None:
    if key not in scalars:
        raise not_a_key(key, scalars)


def range_param(key: str, spec: dict, dtype: pa.DataType | None, scalars: list[str]) -> Param:
    """A range ``{low, high, log}`` of a float or int key, checked."""
    where = f"search.space.{key}"
    _known(key, scalars)
    extra = sorted(set(spec) - RANGE_KEYS)
    if extra:
        raise ConfigError(f"{where}.{extra[0]} is not a key of a range (its keys: high, log, low)")
    for name in ("low", "high"):
        if name not in spec:
            raise ConfigError(f"{where}.{name} must be set (a range is {{low: .., high: .., log: ..}}), got nothing")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise ConfigError(f"{where}.log must be true or false, got {log!r}")
    if dtype not in (pa.float64(), pa.int64()):
        raise ConfigError(f"{where} must be a list of choices: {key} is not a number, so it has no range")
    kind = "int" if dtype == pa.int64() else "float"
    low, high = spec["low"], spec["high"]
    for name, v in (("low", low), ("high", high)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"{where}.{name} must be a finite number, got {v!r}")
        if kind == "int" and not float(v).is_integer():
            raise ConfigError(f"{where}.{name} must be an integer ({key} is an integer key), got {v!r}")
    if low >= high:
        raise ConfigError(f"{where}.low must be < high ({high!r}), got {low!r}")
    if log and low <= 0:
        raise ConfigError(f"{where}.low must be > 0 on a log scale (log: true), got {low!r}")
    cast = int if kind == "int" else float
    return Param(key, kind, cast(low), cast(high), log)


def choice_param(key: str, values: list, dtype: pa.DataType | None, scalars: list[str]) -> Param:
    """A list of choices of any scalar key, checked."""
    where = f"search.space.{key}"
    _known(key, scalars)
    if not values:
        raise ConfigError(f"{where} must list at least one choice, got []")
    if any(isinstance(v, (list, dict)) for v in values):
        raise ConfigError(f"{where} must list scalar choices, got {values!r}")
    if len({json.dumps(v) for v in values}) != len(values):
        raise ConfigError(f"{where} must list each choice once, got {values!r}")
    return Param(key, "choice", choices=tuple(values))


def check_settings(cfg: DictConfig, base: dict[str, Any]) -> Settings:
    """The ``search`` group checked (types by the schema, here values and relations); ConfigError naming the key."""
    s = cfg.search
    if s.name not in SAMPLERS:
        raise ConfigError(f"search must be none or one of {', '.join(SAMPLERS)}, got {s.name!r}")
    if isinstance(s.budget, bool) or not isinstance(s.budget, int) or s.budget < 1:
        raise ConfigError(f"search.budget must be an integer >= 1, got {s.budget!r}")
    if isinstance(s.seed, bool) or not isinstance(s.seed, int) or s.seed < 0:
        raise ConfigError(f"search.seed must be an integer >= 0, got {s.seed!r}")
    if s.batch is not None and (isinstance(s.batch, bool) or not isinstance(s.batch, int) or s.batch < 1):
        raise ConfigError(f"search.batch must be an integer >= 1, or null (= n_jobs), got {s.batch!r}")
    if s.objective not in OBJECTIVES:
        raise ConfigError(f"search.objective must be one of {', '.join(OBJECTIVES)}, got {s.objective!r}")
    floor = s.speed_floor_bls
    if s.objective == "cot" and not (isinstance(floor, (int, float)) and math.isfinite(floor) and floor > 0):
        raise ConfigError(f"search.speed_floor_bls must be > 0 (BL/s) with search.objective=cot, got {floor!r}")
    seeds = cfg.seeds
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigError(f"seeds must be an integer >= 1, got {seeds!r}")
    params = parse_space(s.space, base)
    if s.name == "cmaes":
        check_cmaes(params)
    n_jobs = int(cfg.n_jobs)
    batch = int(s.batch) if s.batch is not None else (n_jobs if n_jobs > 0 else os.cpu_count() or 1)
    first = seed_offset(cfg)
    return Settings(s.name, params, int(s.budget), int(s.seed), batch, s.objective, float(floor), int(seeds), first)


def check_cmaes(params: list[Param]) -> None:
    """CMA-ES samples ranges of two keys or more."""
    for p in params:
        if p.kind == "choice":
            raise ConfigError(
                f"search.space.{p.key} is a list of choices, which CMA-ES cannot sample: use search=tpe (or "
                f"search=random), or give {p.key} a range {{low: .., high: ..}}"
            )
    if len(params) < 2:
        raise ConfigError(
            f"search.space must hold at least two keys for search=cmaes (CMA-ES samples a single key at "
            f"random), got {', '.join(p.key for p in params)}: use search=tpe"
        )


def check_conflicts(overrides: list[str], params: list[Param]) -> None:
    """A grid on the command line, or a fixed value for a searched key, would be silently replaced: refuse it."""
    keys = {p.key for p in params}
    for arg in overrides:
        if "=" not in arg or arg.startswith("-"):
            continue
        key, value = arg.split("=", 1)
        key = key.lstrip("+~")
        if key == "grid" or key.startswith("grid.axes"):
            raise ConfigError(
                f"{key}={value}: a search samples search.space instead of a grid's cells; drop it, or run the grid "
                "with search=none"
            )
        if key in keys:
            raise ConfigError(
                f"{key}={value} would be replaced by the search over {key}: to fix it, drop it from the space "
                f"(~search.space.{key})"
            )


def point_config(base: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """The plain trial config of a point: ``base`` with ``values`` set (dotted keys)."""
    cfg = copy.deepcopy(base)
    for key, value in values.items():
        set_value(cfg, key, value, "search.space")
    return cfg


def check_extremes(
    base: dict[str, Any], params: list[Param], timeout_s: float, check: Callable[[TrialSpec], None] | None = None
) -> None:
    """Every end of every range and every choice must make a valid cell (the rest at the config's values), and
    pass ``check`` (what needs the robot loaded, such as the terrain's size)."""
    for p in params:
        for where, value in p.extremes():
            try:
                cfg = point_config(base, {p.key: value})
                cell = Cell(0, {p.key: value}, cfg, "", trial_spec(cfg))
                fits_in_timeout(cell, timeout_s)
                if check is not None:
                    check(cell.spec)
            except ConfigError as exc:
                raise ConfigError(f"search.space.{p.key}{where} = {value!r}: {exc}") from None


def where(values: dict[str, Any]) -> str:
    """A point's values as a message says them."""
    return ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items())
