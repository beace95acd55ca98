"""The Parquet store of a run: one row per trial under ``<run>/results/``, a fixed schema, atomic part files.

Each finished trial is written as its own part file: first to a hidden temporary file, then renamed, so a crash
never leaves a broken file and readers (which skip hidden files) never see half a file. At the end of a sweep
the parts are compacted into ``results/results.parquet``. Readers de-duplicate on ``trial_key``, so a crash
between compaction and clean-up loses nothing and doubles nothing.
"""

from __future__ import annotations

import dataclasses
import json
import os
import typing
import uuid
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from .errors import StoreError
from .row import KEY_COLUMNS, OUTCOME_COLUMNS, PROVENANCE_COLUMNS
from .schema import TRIAL_GROUPS, Config
from .typed import optional_inner, schema_hints

CONFIG_NAME = "config.yaml"
"""The resolved config of a run, saved beside its data."""
RESULTS_DIR = "results"
COMPACT_NAME = "results.parquet"
_ARROW = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}


def _arrow_type(hint: Any, value: Any) -> pa.DataType:
    if hint in _ARROW:
        return _ARROW[hint]
    if isinstance(value, bool):  # a free (Any) value: by what it holds
        return pa.bool_()
    if isinstance(value, int):
        return pa.int64()
    if isinstance(value, float):
        return pa.float64()
    return pa.string()


def config_columns(trial_cfg: dict[str, Any]) -> tuple[dict[str, Any], dict[str, pa.DataType]]:
    """Every parameter of a plain trial config as a column named by its dotted key, with its Arrow type.

    Types come from the schema (so a null has the type it would have); lists (the coupling matrix, spawn angles,
    link names) are stored as JSON text.
    """
    values: dict[str, Any] = {}
    types_: dict[str, pa.DataType] = {}

    def walk(key: str, value: Any, hint: Any) -> None:
        hint = optional_inner(hint)
        if dataclasses.is_dataclass(hint) and isinstance(value, dict):
            field_hints = schema_hints(hint)
            for name, v in value.items():
                walk(f"{key}.{name}", v, field_hints.get(name, Any))
        elif typing.get_origin(hint) is dict and isinstance(value, dict):
            inner = typing.get_args(hint)[1]
            for name, v in value.items():
                walk(f"{key}.{name}", v, inner)
        elif isinstance(value, (list, tuple)) or typing.get_origin(hint) is list:
            values[key], types_[key] = (None if value is None else json.dumps(value)), pa.string()
        elif dataclasses.is_dataclass(hint):  # a null section (robot.firmware on the Laikago)
            values[key], types_[key] = None, pa.string()
        else:
            types_[key] = _arrow_type(hint, value)
            values[key] = float(value) if types_[key] == pa.float64() and value is not None else value

    group_hints = schema_hints(Config)
    for group in TRIAL_GROUPS:
        walk(group, trial_cfg[group], group_hints[group])
    return values, types_


def run_schema(config_types: dict[str, pa.DataType]) -> pa.Schema:
    """The fixed schema of a run: keys, config columns (sorted), outcomes and metrics, provenance."""
    declared = [*KEY_COLUMNS.items(), *OUTCOME_COLUMNS.items(), *PROVENANCE_COLUMNS.items()]
    fields = [
        *((name, _ARROW[kind]) for name, kind in KEY_COLUMNS.items()),
        *sorted(config_types.items()),
        *((name, _ARROW[kind]) for name, kind in [*OUTCOME_COLUMNS.items(), *PROVENANCE_COLUMNS.items()]),
    ]
    clash = set(config_types) & {name for name, _ in declared}
    if clash:  # pragma: no cover - a schema bug: a config key named like a result column
        raise StoreError(f"config columns {sorted(clash)} clash with result columns of sweep/row.py")
    return pa.schema([pa.field(name, dtype) for name, dtype in fields])


class ResultStore:
    """Appends rows of one run as atomic part files under ``<run>/results/`` with a fixed schema."""

    def __init__(self, run_dir: Path | str, schema: pa.Schema) -> None:
        self.run_dir = Path(run_dir)
        self.dir = self.run_dir / RESULTS_DIR
        self.dir.mkdir(parents=True, exist_ok=True)
        self.schema = schema
        existing = self._existing_schema()
        if existing is not None and not existing.equals(schema):
            new, old = set(schema.names), set(existing.names)
            only_new, only_old = sorted(new - old), sorted(old - new)
            if only_new or only_old:
                what = f"columns only now: {only_new[:4]}; only there: {only_old[:4]}"
            else:
                changed = [n for n in schema.names if schema.field(n).type != existing.field(n).type]
                what = f"column types differ: {changed[:4]}"
            raise StoreError(
                f"{self.dir} holds results of a differently shaped config ({what}); "
                "resume it with the config and harness it was started with, or start a new run"
            )

    def _existing_schema(self) -> pa.Schema | None:
        for path in sorted(self.dir.glob("*.parquet")):
            return pq.read_schema(path)
        return None

    def done_keys(self) -> set[str]:
        """trial_key of every trial already stored (compacted file and parts)."""
        keys: set[str] = set()
        for path in self.dir.glob("*.parquet"):
            keys.update(pq.read_table(path, columns=["trial_key"]).column("trial_key").to_pylist())
        return keys

    def harness_versions(self) -> set[int]:
        """The harness versions of the rows stored so far (a run should hold one)."""
        versions: set[int] = set()
        for path in self.dir.glob("*.parquet"):
            versions.update(pq.read_table(path, columns=["harness_version"]).column("harness_version").to_pylist())
        return versions

    def append(self, rows: list[dict[str, Any]]) -> Path:
        """Write ``rows`` as one new part file, atomically; return its path.

        StoreError naming the column if a row holds one the run's schema does not have (it would be lost).
        """
        names = set(self.schema.names)
        for row in rows:
            extra = sorted(set(row) - names)
            if extra:
                raise StoreError(
                    f"result column {extra[0]!r} is not in the run's schema (declare it in sweep/row.py); "
                    f"row of trial {row.get('trial_key')!r}"
                )
        table = pa.Table.from_pylist([{name: row.get(name) for name in self.schema.names} for row in rows], self.schema)
        name = f"part-{uuid.uuid4().hex}.parquet"
        return _atomic_write(table, self.dir / name)

    def compact(self) -> Path:
        """Merge every part (and an earlier compacted file) into ``results.parquet``; remove merged parts."""
        parts = sorted(p for p in self.dir.glob("*.parquet"))
        target = self.dir / COMPACT_NAME
        if not parts:
            return target
        table = _dedupe(pa.concat_tables([pq.read_table(p, schema=self.schema) for p in parts]))
        _atomic_write(table, target)
        for p in parts:
            if p != target:
                p.unlink(missing_ok=True)
        return target


def _atomic_write(table: pa.Table, path: Path) -> Path:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    pq.write_table(table, tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def _dedupe(table: pa.Table) -> pa.Table:
    keys = table.column("trial_key").to_pylist()
    last = {k: i for i, k in enumerate(keys)}
    if len(last) == len(keys):
        return table
    return table.take(sorted(last.values()))


def load_results(run_dir: Path | str) -> pd.DataFrame:
    """All trials of a run as a DataFrame (one row per trial_key), whether or not the run was compacted."""
    d = Path(run_dir) / RESULTS_DIR
    paths = sorted(d.glob("*.parquet")) if d.is_dir() else []
    if not paths:
        raise FileNotFoundError(f"no results in {d} (is {run_dir} a run directory of `python -m sweep`?)")
    schema = pq.read_schema(paths[0])
    table = _dedupe(pa.concat_tables([pq.read_table(p, schema=schema) for p in paths]))
    return table.to_pandas()
