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

from .config import TRIAL_GROUPS, Config, optional_inner, schema_hints
from .metrics import METRIC_COLUMNS

CONFIG_NAME = "config.yaml"
"""The resolved config of a run, saved beside its data."""
RESULTS_DIR = "results"
COMPACT_NAME = "results.parquet"

KEY_COLUMNS: dict[str, pa.DataType] = {
    "trial_key": pa.string(),
    "cell_key": pa.string(),
    "gait": pa.string(),
    "robot": pa.string(),
    "seed": pa.int64(),
    "seed_index": pa.int64(),
}
OUTCOME_COLUMNS: dict[str, pa.DataType] = {
    "status": pa.string(),
    "error": pa.string(),
    "fell": pa.bool_(),
    "fall_time_s": pa.float64(),
    "fall_cause": pa.string(),
    **{name: pa.float64() for name in METRIC_COLUMNS},
    "sim_steps": pa.int64(),
    "wall_s": pa.float64(),
    "body_length_m": pa.float64(),
    "mass_kg": pa.float64(),
}
PROVENANCE_COLUMNS: dict[str, pa.DataType] = {
    "project_version": pa.string(),
    "git_commit": pa.string(),
    "pybullet_version": pa.string(),
    "started_at": pa.string(),  # ISO 8601 UTC, when the trial started
    "host": pa.string(),
}


def _arrow_type(hint: Any, value: Any) -> pa.DataType:
    if hint is bool:
        return pa.bool_()
    if hint is int:
        return pa.int64()
    if hint is float:
        return pa.float64()
    if hint is str:
        return pa.string()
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
    fields = [
        *KEY_COLUMNS.items(),
        *sorted(config_types.items()),
        *OUTCOME_COLUMNS.items(),
        *PROVENANCE_COLUMNS.items(),
    ]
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
            missing = sorted(set(schema.names) ^ set(existing.names))
            raise ValueError(
                f"{self.dir} holds results of a differently shaped config (columns differ: {missing[:6]}); "
                "resume it with the config it was started with, or start a new run"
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

    def append(self, rows: list[dict[str, Any]]) -> Path:
        """Write ``rows`` as one new part file, atomically; return its path."""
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
