"""Search beyond the grid: an Optuna study over config keys, run by the sweep's runner into the sweep's store.

``python -m sweep search=tpe|cmaes|random search.budget=N [search.seed=S] [seeds=K]``. Each study trial is a
point of ``search.space``: the run's config with those keys set (:func:`sweep.run.grid.set_value`), checked as a
cell (:func:`sweep.trial.spec.trial_spec`), run with ``seeds`` seeds (:mod:`sweep.config.identity` keys and seeds) by
:class:`sweep.run.runner.TrialRunner` on loky or Dask and stored as ordinary rows with its number in
``search_trial``. So heatmaps, ``make best``, ``best.yaml`` and the replay read a study as they read a grid.

Points are asked ``search.batch`` at a time; each is told its objective once all its seeds are back, and the
next batch is asked when the whole batch is told: the proposals depend on the config, the seed and the batch,
never on how many workers run them or in which order they finish. The study lives in ``<run>/search.journal``
(Optuna's JournalStorage with a file backend: no server, no SQLite). A resume first completes the points that
were in flight (seeds already stored are not rerun), then asks new points until the study holds ``budget``
finished trials: none is lost, none runs twice. A point whose cell was run before (a repeated choice) is told
the same result without running again. Bad input is refused, one line naming the key, before any trial.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pandas as pd
import pyarrow as pa
from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError
from sweep.config.identity import HARNESS_VERSION, cell_key, trial_key, trial_seed
from sweep.config.schema import OBJECTIVES, SAMPLERS, StabilityConfig
from sweep.run.grid import Axis, Cell, Task, set_value
from sweep.run.selection import cell_summary, stable_cells
from sweep.run.store import CONFIG_NAME, RESULTS_DIR, config_columns, load_results
from sweep.trial.row import new_tally, stored_row, tally
from sweep.trial.spec import trial_config, trial_spec

JOURNAL_NAME = "search.journal"
"""The study's Optuna journal, in the run directory (``optuna-dashboard <run>/search.journal`` reads it)."""
STUDY_NAME = "search"
RANGE_KEYS = frozenset({"low", "high", "log"})
FAILED_SPEED_BLS = -1.0
"""What a failed point (a seed fell or errored, or its means break the stability limits) is told with
objective=speed: below any stable forward gait."""
FAILED_COT = 100.0
"""What a failed point, or one slower than speed_floor_bls, is told with objective=cot: above any cost of
transport the models reach (Laikago ~0.6, Bittle ~4)."""
TPE_STARTUP = 10
"""Random points before TPE builds its model (Optuna's default)."""
IDENTITY = ("name", "space", "seed", "objective", "speed_floor_bls", "seeds")
"""What a study is: resuming it with another of these is refused (budget and batch may change)."""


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
        """(where, value) of every value a check must accept: both ends of a range, every choice."""
        if self.kind == "choice":
            return [(f"[{i}]", v) for i, v in enumerate(self.choices)]
        return [(".low", self.low), (".high", self.high)]


@dataclass
class Settings:
    """A checked ``search`` group."""

    name: str
    params: list[Param]
    budget: int
    seed: int
    batch: int
    objective: str
    speed_floor_bls: float
    seeds: int

    @property
    def direction(self) -> str:
        return "maximize" if self.objective == "speed" else "minimize"

    def identity(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "space": {p.key: p.described() for p in self.params},
            "seed": self.seed,
            "objective": self.objective,
            "speed_floor_bls": self.speed_floor_bls if self.objective == "cot" else None,
            "seeds": self.seeds,
        }


@dataclass
class Point:
    """A study trial being evaluated: its cell and the trials of its seeds."""

    number: int
    trial_id: int
    cell: Cell
    tasks: list[Task]
    told: bool = False


@dataclass
class Outcome:
    value: float
    speed_bls: float
    cost_of_transport: float
    seeds_up: int
    result: str  # "stable", or why the point failed


@dataclass
class Progress:
    asked_s: float = 0.0  # in study.ask
    told_s: float = 0.0  # in study.tell and the trial's attributes
    told: int = 0
    reused: int = 0
    resumed: int = 0
    history: list = field(default_factory=list)


def search_name(cfg: DictConfig) -> str:
    """``search.name`` of a config, ``none`` for a config without a search group (written before it existed)."""
    name = OmegaConf.select(cfg, "search.name", default="none", throw_on_missing=False)
    return "none" if name is None else str(name)


# ----------------------------------------------------------------------------------------------- checks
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
    n_jobs = int(cfg.n_jobs)
    batch = int(s.batch) if s.batch is not None else (n_jobs if n_jobs > 0 else os.cpu_count() or 1)
    return Settings(s.name, params, int(s.budget), int(s.seed), batch, s.objective, float(floor), int(seeds))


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
        set_value(cfg, key, value)
    return cfg


def check_extremes(base: dict[str, Any], params: list[Param], timeout_s: float) -> None:
    """Every end of every range and every choice must make a valid cell (the rest at the config's values)."""
    from sweep.run.app import fits_in_timeout

    for p in params:
        for where, value in p.extremes():
            try:
                cfg = point_config(base, {p.key: value})
                cell = Cell(0, {p.key: value}, cfg, "", trial_spec(cfg))
                fits_in_timeout(cell, timeout_s)
            except ConfigError as exc:
                raise ConfigError(f"search.space.{p.key}{where} = {value!r}: {exc}") from None


# ----------------------------------------------------------------------------------------------- the run's kind
def _saved_search(run_dir: Path) -> dict | None:
    """The search group saved in the run's config.yaml (None without one: no config.yaml, or a grid of old)."""
    saved = run_dir / CONFIG_NAME
    if not saved.is_file():
        return None
    data = OmegaConf.to_container(OmegaConf.load(saved), resolve=False)
    return data.get("search") or {"name": "none"}


def check_run_kind(cfg: DictConfig, run_dir: Path) -> None:
    """A run directory holds a grid or one study: running the other kind into it is refused, naming it."""
    saved = _saved_search(Path(run_dir))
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


def _shown(v: Any) -> str:
    return json.dumps(v, separators=(", ", ": "))


def check_same_study(settings: Settings, run_dir: Path, cfg: DictConfig) -> None:
    """Resuming a study with another space, seed, objective or seeds (or other fixed values) is refused."""
    from sweep.run.app import check_same_experiment

    saved = _saved_search(run_dir)
    if saved is None:
        return
    old_cfg = OmegaConf.load(run_dir / CONFIG_NAME)
    old = identity_of(old_cfg, saved)
    differ(old, settings.identity(), run_dir)
    axes = [Axis(p.key, ()) for p in settings.params]
    check_same_experiment(cfg, SimpleNamespace(axes=axes), run_dir)


def identity_of(old_cfg: DictConfig, saved: dict) -> dict:
    """The identity (:data:`IDENTITY`) of the study saved in a run's config.yaml, as Settings.identity says it."""
    base = trial_config(old_cfg)
    params = parse_space(saved.get("space") or {}, base)
    return {
        "name": saved.get("name"),
        "space": {p.key: p.described() for p in params},
        "seed": saved.get("seed"),
        "objective": saved.get("objective"),
        "speed_floor_bls": saved.get("speed_floor_bls") if saved.get("objective") == "cot" else None,
        "seeds": old_cfg.get("seeds"),
    }


def differ(old: dict, new: dict, run_dir: Path) -> None:
    for key in IDENTITY:
        if old.get(key) == new.get(key):
            continue
        name = "seeds" if key == "seeds" else f"search.{key}"
        if key == "space":
            a, b = old.get(key) or {}, new.get(key) or {}
            keys = [k for k in [*a, *(k for k in b if k not in a)] if a.get(k) != b.get(k)]
            what = "; ".join(
                f"{k}: {_shown(a[k]) if k in a else 'not searched'} there, {_shown(b[k]) if k in b else 'not searched'}"
                " now"
                for k in keys[:2]
            )
            if not keys:  # the same keys in another order: another study's parameters' order
                what = f"order {', '.join(a)} there, {', '.join(b)} now"
        else:
            what = f"{old.get(key)!r} there, {new.get(key)!r} now"
        raise ConfigError(
            f"{name} differs from the study in {run_dir} ({what}); resume it with the settings it was started "
            "with, or run into a new directory"
        )


# ----------------------------------------------------------------------------------------------- the study
def _journal_backend(path: Path, synced: bool):
    from optuna.storages.journal import JournalFileBackend, JournalFileOpenLock
    from optuna.storages.journal._file import get_lock_file

    class BatchSynced(JournalFileBackend):
        """Optuna's journal file, each line written at once but made durable (fsync) once a batch.

        Optuna's own backend syncs every line: about six a point (its creation, each parameter, its value), some
        ms each, more than the TPE model costs. A written line is in the kernel's cache, so a killed sweep (even
        by SIGKILL) loses none; a machine that loses power can lose the lines since the last batch, whose
        points a resume then asks anew (their rows stay in the store).
        """

        def append_logs(self, logs: list[dict[str, Any]]) -> None:
            with get_lock_file(self._lock):
                text = "\n".join(json.dumps(log, separators=(",", ":")) for log in logs) + "\n"
                with open(self._file_path, "ab") as f:
                    f.write(text.encode("utf-8"))

        def sync(self) -> None:
            with open(self._file_path, "ab") as f:
                os.fsync(f.fileno())

    return (BatchSynced if synced else JournalFileBackend)(str(path), lock_obj=JournalFileOpenLock(str(path)))


def journal_storage(run_dir: Path):
    """(storage, backend) of the run's study: Optuna's journal in one file of the run directory."""
    from optuna.storages import JournalStorage

    path = run_dir / JOURNAL_NAME
    # The run lock (sweep.run.store.run_lock) makes this process the study's only writer: a lock file left by a
    # process that was killed while appending is stale, and would make every append wait for its grace period.
    Path(f"{path}.lock").unlink(missing_ok=True)
    backend = _journal_backend(path, synced=True)
    return JournalStorage(backend), backend


def load_study(run_dir: Path | str):
    """The study of a search run, for reading (reports, benchmarks); FileNotFoundError without a journal."""
    import optuna
    from optuna.storages import JournalStorage

    path = Path(run_dir) / JOURNAL_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no study in {run_dir}: no {JOURNAL_NAME} (is it a run of `python -m sweep search=`?)")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(_journal_backend(path, synced=False))
    return optuna.load_study(study_name=STUDY_NAME, storage=storage)


def sampler_seed(seed: int, trials: int) -> int:
    """The sampler's seed: ``seed`` for a new study; for a resumed one, a seed of its own from ``trials`` already
    in the study, so that it does not draw again the random points it drew before the stop."""
    if trials == 0:
        return seed
    return int.from_bytes(hashlib.sha256(f"{seed}/{trials}".encode()).digest()[:4], "big") & 0x7FFFFFFF


def make_sampler(name: str, seed: int):
    import optuna

    if name == "tpe":
        # multivariate: one model of all the keys (the optimum lies along a ridge of omega_swing and the gains);
        # constant liar: points in flight count as bad, so a batch spreads out instead of asking one point twice
        return optuna.samplers.TPESampler(
            seed=seed,
            multivariate=True,
            constant_liar=True,
            n_startup_trials=TPE_STARTUP,
        )
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=seed)


def open_study(settings: Settings, run_dir: Path):
    """The run's study, created with its identity or loaded and checked against it; ConfigError naming the key."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    storage, backend = journal_storage(run_dir)
    names = [s.study_name for s in optuna.study.get_all_study_summaries(storage)]
    trials = 0
    if STUDY_NAME in names:
        loaded = optuna.load_study(study_name=STUDY_NAME, storage=storage)
        differ(loaded.user_attrs.get("identity", {}), settings.identity(), run_dir)
        trials = len(loaded.get_trials(deepcopy=False))
    study = optuna.create_study(
        study_name=STUDY_NAME,
        storage=storage,
        sampler=make_sampler(settings.name, sampler_seed(settings.seed, trials)),
        direction=settings.direction,
        load_if_exists=True,
    )
    if STUDY_NAME not in names:
        study.set_user_attr("identity", settings.identity())
        study.set_user_attr("harness_version", HARNESS_VERSION)
    backend.sync()
    return study, storage, backend


def objective(rows: list[dict], settings: Settings, limits: StabilityConfig) -> Outcome:
    """A point's value from its seeds' rows: stable (:func:`sweep.run.selection.stable_cells`, as make best) or not."""
    df = pd.DataFrame(rows).assign(cell_key="point")
    summary = cell_summary(df, [])
    stable = not stable_cells(summary, limits).empty
    speed = float(summary["speed_bls"].iloc[0])
    cot = float(pd.to_numeric(df["cost_of_transport"], errors="coerce").mean())
    up = int((df["status"] == "ok").sum())
    if up < len(df):
        kinds = df.loc[df["status"] != "ok", "status"].value_counts().to_dict()
        result = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    elif not stable:
        result = "outside the stability limits"
    else:
        result = "stable"
    if settings.objective == "speed":
        value = speed if stable else FAILED_SPEED_BLS
    else:
        if stable and speed < settings.speed_floor_bls:
            result = f"slower than speed_floor_bls={settings.speed_floor_bls:g}"
        value = cot if result == "stable" and math.isfinite(cot) else FAILED_COT
    return Outcome(value, _finite(speed), _finite(cot), up, result)


def _finite(v: float) -> float | None:
    """A number for the journal (JSON): None for NaN."""
    return v if math.isfinite(v) else None


# ----------------------------------------------------------------------------------------------- the run
def run_search(
    cfg: DictConfig,
    run_dir: Path,
    overrides: list[str],
    tell: Callable[[str], None],
    until: Callable[[float], bool] | None = None,
) -> dict:
    """Run (or continue) the study of ``cfg`` into ``run_dir``; return run_sweep's summary, with ``search``.

    ``until`` (the benchmark's): no batch is asked after one in which a stable point's told value satisfies it.
    """
    from sweep.run.app import SweepPlan as Plan
    from sweep.run.app import (
        check_run_keys,
        open_store,
        progress_bar,
        provenance,
        stability_limits,
        summarize,
        update_latest,
    )
    from sweep.run.runner import TrialRunner, backend
    from sweep.run.store import run_lock
    from sweep.trial.model import model_fingerprint
    from sweep.trial.world import World

    check_run_keys(cfg)
    limits = stability_limits(cfg)
    base = trial_config(cfg)
    trial_spec(base)  # every fixed value is checked, even one that the search then replaces
    settings = check_settings(cfg, base)
    check_conflicts(list(overrides), settings.params)
    check_extremes(base, settings.params, float(cfg.trial_timeout_s))
    check_same_study(settings, run_dir, cfg)
    base_spec = trial_spec(base)
    World(base_spec.robot, base_spec.sim).close()  # joint and link names, URDF path: checked once
    models: dict[str, str] = {}
    _, types_ = config_columns(base)
    prov = provenance()
    to_save = OmegaConf.to_container(cfg, resolve=True)
    to_save["grid"] = {"name": "search", "axes": nested({p.key: p.axis_values() for p in settings.params})}
    stats = new_tally()
    progress = Progress()
    points: dict[int, Point] = {}
    runner = None
    with (
        backend(cfg.backend, cfg.dask.address, int(cfg.n_jobs), bool(cfg.wait_for_workers)) as client,
        run_lock(run_dir),
    ):
        store, set_aside = open_store(run_dir, types_, tell)
        saved = run_dir / CONFIG_NAME
        tmp = saved.with_name(f".{CONFIG_NAME}.tmp")
        tmp.write_text(OmegaConf.to_yaml(OmegaConf.create(to_save)))
        os.replace(tmp, saved)
        study, storage, journal = open_study(settings, run_dir)
        rows: dict[str, dict] = {}
        if store.stored_keys():
            done = store.done_keys(retry_errors=bool(cfg.retry_errors))
            old = load_results(run_dir, on_damaged=None)
            rows = {r["trial_key"]: r for r in old.to_dict("records") if r["trial_key"] in done}
        from optuna.trial import TrialState

        trials = study.get_trials(deepcopy=False)
        finished = sum(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in trials)
        in_flight = [t for t in trials if t.state == TrialState.RUNNING]
        dists = {p.key: p.distribution() for p in settings.params}
        n_todo = max(0, settings.budget - finished)
        wall0 = time.perf_counter()
        stranded = False

        def point(number: int, trial_id: int, values: dict) -> Point:
            pcfg = point_config(base, values)
            try:
                spec = trial_spec(pcfg)
            except ConfigError as exc:  # the ends were checked; a relation between two keys can still fail
                raise ConfigError(f"search trial {number} ({_where(values)}): {exc}") from None
            key = cell_key(pcfg)
            model = models.get(spec.robot.urdf) or models.setdefault(spec.robot.urdf, model_fingerprint(spec.robot))
            cell = Cell(number, dict(values), pcfg, key, spec)
            tasks = []
            for s in range(settings.seeds):
                seed = trial_seed(pcfg, s)
                tasks.append(Task(trial_key(pcfg, seed, model), key, number, s, seed, spec))
            return Point(number, trial_id, cell, tasks)

        def tell_point(p: Point) -> None:
            out = objective([rows[t.key] for t in p.tasks], settings, limits)
            t0 = time.perf_counter()
            storage.set_trial_user_attr(  # one journal line: what make optimize-report plots
                p.trial_id,
                "result",
                {
                    "cell_key": p.cell.key,
                    "speed_bls": out.speed_bls,
                    "cost_of_transport": out.cost_of_transport,
                    "seeds_up": out.seeds_up,
                    "result": out.result,
                },
            )
            study.tell(p.number, out.value)
            progress.told_s += time.perf_counter() - t0
            progress.told += 1
            progress.history.append((p.number, out.value, out.result))
            p.told = True

        with progress_bar(n_todo * settings.seeds, bool(cfg.progress)) as bar:
            runner = TrialRunner.for_sweep(cfg, client, say=tell)
            while finished < settings.budget and not stranded:
                if in_flight:  # the points a stop left in flight: completed first, none asked again
                    batch = [point(t.number, t._trial_id, t.params) for t in in_flight]
                    progress.resumed += len(batch)
                    in_flight = []
                else:
                    batch = []
                    for _ in range(min(settings.batch, settings.budget - finished)):
                        t0 = time.perf_counter()
                        trial = study.ask(dists)
                        progress.asked_s += time.perf_counter() - t0
                        batch.append(point(trial.number, trial._trial_id, trial.params))
                    journal.sync()  # the batch's points are in the journal before any of their trials runs
                waiting: dict[str, list[Point]] = {}
                todo: list[Task] = []
                for p in batch:
                    missing = [t for t in p.tasks if t.key not in rows]
                    if not missing:
                        progress.reused += 1
                        tell_point(p)
                        bar.update(settings.seeds)
                        continue
                    bar.update(settings.seeds - len(missing))
                    for t in missing:
                        if t.key not in waiting:
                            todo.append(t)
                        waiting.setdefault(t.key, []).append(p)
                for row in runner.run(todo):
                    owners = waiting[row["trial_key"]]
                    first = owners[0]
                    task = next(t for t in first.tasks if t.key == row["trial_key"])
                    full = stored_row(
                        row, first.cell, task, config_columns(first.cell.config)[0], prov, search_trial=first.number
                    )
                    store.append([full])
                    tally(stats, row, bar)
                    if row.get("error_kind") == "infrastructure" and str(row.get("error")).startswith("not run"):
                        stranded = True  # no worker was left (runner.lost_row): the point stays in flight
                        continue
                    rows[row["trial_key"]] = full
                    for p in owners:
                        if not p.told and all(t.key in rows for t in p.tasks):
                            tell_point(p)
                journal.sync()
                finished += sum(p.told for p in batch)
                points.update({p.number: p for p in batch})
                if until is not None and any(until(v) for n, v, r in progress.history if r == "stable"):
                    break
        wall = time.perf_counter() - wall0
        results = store.compact()
    update_latest(run_dir)
    df = load_results(run_dir)
    axes = [Axis(p.key, ()) for p in settings.params]
    cells_by_key = {c: None for c in df["cell_key"]}
    plan = Plan(axes, [SimpleNamespace(key=k) for k in cells_by_key], [None] * len(df))
    summary = summarize(df, plan, run_dir, wall, stats, float(cfg.sim.dt), limits)
    all_trials = study.get_trials(deepcopy=False)
    best = None
    complete = [t for t in all_trials if t.state == TrialState.COMPLETE]
    if complete:
        b = study.best_trial
        best = {"number": b.number, "value": b.value, "result": (b.user_attrs.get("result") or {}).get("result")}
    summary.update(
        results=str(results),
        retried=0,
        lost_workers=runner.lost_workers if runner else 0,
        stranded=runner.stranded if runner else 0,
        set_aside=[str(dest) for _, dest, _ in set_aside],
        search={
            "sampler": settings.name,
            "objective": settings.objective,
            "budget": settings.budget,
            "batch": settings.batch,
            "finished": sum(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in all_trials),
            "told_now": progress.told,
            "resumed": progress.resumed,
            "reused": progress.reused,
            "in_flight": sum(t.state == TrialState.RUNNING for t in all_trials),
            "optimizer_s": progress.asked_s + progress.told_s,
            "ask_s": progress.asked_s,
            "tell_s": progress.told_s,
            "wall_s": wall,
            "best": best,
            "journal": str(run_dir / JOURNAL_NAME),
        },
    )
    summary["trials"] = len(df)
    summary["skipped"] = len(df) - stats["run"]
    return summary


def _where(values: dict) -> str:
    return ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items())


def nested(flat: dict[str, Any]) -> dict:
    """Dotted keys as nested mappings (as grid.axes and search.space are written)."""
    out: dict = {}
    for key, value in flat.items():
        *path, leaf = key.split(".")
        node = out
        for part in path:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def format_search(s: dict) -> str:
    """The summary's lines about the study."""
    per = s["optimizer_s"] / s["told_now"] if s["told_now"] else math.nan
    wall = s["wall_s"] / s["told_now"] if s["told_now"] else math.nan
    lines = [
        f"search     {s['sampler']}, objective {s['objective']}: {s['finished']} of {s['budget']} trials finished "
        f"({s['told_now']} now, batches of {s['batch']}"
        + (f", {s['resumed']} completed from before the stop" if s["resumed"] else "")
        + (f", {s['reused']} repeated a point already run" if s["reused"] else "")
        + ")"
    ]
    if s["in_flight"]:
        lines.append(f"           {s['in_flight']} trials in flight: resume= completes them")
    b = s["best"]
    if b:
        unit = "BL/s" if s["objective"] == "speed" else "(cost of transport)"
        lines.append(f"           best trial #{b['number']}: {b['value']:.4g} {unit}, {b['result']}")
    if s["told_now"]:
        lines.append(
            f"           optimiser {per * 1e3:.1f} ms a trial (ask + tell), against {wall:.2f} s of wall time a trial"
        )
    lines.append(f"           study {s['journal']} (optuna-dashboard reads it)")
    return "\n".join(lines)
