"""The Parquet store of a run: one row per trial under ``<run>/results/``, a fixed schema, atomic part files.

Each finished trial is written as its own part file: first to a hidden temporary file, then renamed, so a crash
never leaves a broken file and readers (which skip hidden files) never see half a file. At the end of a sweep
the parts are compacted into ``results/results.parquet``; meanwhile every :data:`PARTS_PER_CHUNK` parts are merged
into a chunk file the same way (written atomically, then the parts removed), so no directory grows past a few
thousand files however long the run. Readers de-duplicate on ``trial_key`` (a row that ran
wins over an error row, then the newest), so a crash between compaction and clean-up loses nothing and doubles
nothing, and a retried trial's new row replaces its error row. A reader that finds a part gone (merged by a
compaction meanwhile) lists the files again. A file that cannot be read is named and skipped by readers, and
set aside into ``<run>/damaged/`` (never deleted, and outside the dataset) by the sweep, which then runs its
trials again. One sweep at a time writes a run: :func:`run_lock`.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import sys
import typing
import uuid
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pyarrow as pa
from omegaconf import OmegaConf

from sweep.config.errors import StoreError, error_line
from sweep.config.schema import TRIAL_GROUPS, Config
from sweep.config.typed import optional_inner, schema_hints
from sweep.run.tables import pc, pd, pq
from sweep.trial.row import KEY_COLUMNS, OUTCOME_COLUMNS, PROVENANCE_COLUMNS, RETRIED_KINDS

CONFIG_NAME = "config.yaml"
"""The resolved config of a run, saved beside its data."""
RESULTS_DIR = "results"
COMPACT_NAME = "results.parquet"
DAMAGED_DIR = "damaged"
"""Beside results/ (outside the dataset): files that could not be read, set aside by the sweep (kept for a
post-mortem)."""
LOCK_NAME = ".sweep.lock"
"""In the run directory while a sweep writes it: the writer's pid, under an flock (released when it dies)."""
PARTS_PER_CHUNK = 1000
"""Part files a run's ``results/`` holds at most while it runs: at this many the store merges them into one
chunk file (``chunk-<id>.parquet``), so that a run of 10^5 trials keeps about a hundred files, not 10^5 (a
directory of 10^5 files is slow to list, to back up and to resume from)."""
READ_ATTEMPTS = 5
"""Times a reader lists the files again when a compaction removed a part it was about to read."""
_ARROW = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
_KEY_SCHEMA = pa.schema([pa.field(name, pa.string()) for name in ("trial_key", "status", "error_kind", "started_at")])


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
        raise StoreError(f"config columns {sorted(clash)} clash with result columns of sweep/trial/row.py")
    return pa.schema([pa.field(name, dtype) for name, dtype in fields])


def _read(path: Path, columns: list[str] | None = None) -> pa.Table:
    """The table in ``path``, read through one open file: a compaction that replaces the file meanwhile cannot
    mix the old file's footer with the new one's pages (pyarrow opens a path more than once)."""
    with open(path, "rb") as fh:
        return pq.ParquetFile(fh).read(columns=columns)


def _set_aside(path: Path, run_dir: Path) -> Path:
    """Move a damaged file of the run into ``<run>/damaged/`` under a name that overwrites nothing; return where
    it went. Outside the dataset folder: Parquet readers (pandas, pyarrow) descend into subfolders, and one
    unreadable file there would make the whole dataset unreadable."""
    dest_dir = Path(run_dir) / DAMAGED_DIR
    dest_dir.mkdir(exist_ok=True)
    dest = dest_dir / path.name
    if dest.exists():
        dest = dest_dir / f"{path.stem}.{uuid.uuid4().hex[:8]}{path.suffix}"
    os.replace(path, dest)
    return dest


@contextmanager
def run_lock(run_dir: Path | str) -> Iterator[Path]:
    """Hold the run directory for this process while it writes: StoreError naming the holder's pid otherwise.

    An flock on ``<run>/.sweep.lock``, which the kernel releases when its holder dies (even by SIGKILL): a lock
    left by a dead process is simply taken. The file holds the holder's pid, for the message.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise StoreError(
                f"{run_dir} is being written by another sweep (pid {holder}, lock {path}): wait for it to end, "
                "or run into another directory"
            ) from None
        try:
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                break  # locked the file that is at the path (not one its last holder had just removed)
        except FileNotFoundError:
            pass
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        path.unlink(missing_ok=True)
        os.close(fd)


def run_writer(run_dir: Path | str) -> str | None:
    """The pid (as the lock file says it) of the sweep writing ``run_dir`` now, or None if none holds its lock
    (:func:`run_lock`): a shared flock tried and let go at once, the lock file never made."""
    path = Path(run_dir) / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # no lock file: no sweep is writing
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
    finally:
        os.close(fd)  # closing the file lets go of a lock taken
    return None


KEY_READ = ("trial_key", "status", "error_kind", "started_at")
"""The columns that say which trials a run holds and which of them are done (:meth:`ResultStore.done_keys`)."""


@dataclasses.dataclass
class Scan:
    """What opening a run's store reads, in one pass over its files: the files set aside as damaged, the harness
    versions of its rows, and the :data:`KEY_READ` columns of every row."""

    set_aside: list[tuple[Path, Path, str]]
    harness_versions: set[int]
    keys: pa.Table


def scan_store(run_dir: Path | str) -> Scan:
    """Read every results file of the run once: move each one that cannot be read into <run>/damaged/ (its trials
    are then missing, so a resume runs them again); keep the harness versions and the key columns of the rest.

    Only what a resume needs is read (:func:`_read_keys`): each file's footer (a file cut short, overwritten or not
    Parquet at all fails there) and its key and version columns. A page of another column that no longer decodes
    is found when the file is read whole: by the readers (:func:`load_results` names and skips it) and by the
    store's merges and compaction, which set it aside (:meth:`ResultStore._table`). Take :func:`run_lock` first.
    """
    set_aside, versions, keys = [], set(), []
    for path in sorted((Path(run_dir) / RESULTS_DIR).glob("*.parquet")):
        try:
            table = _read_keys(path)
        except FileNotFoundError:
            raise
        except (pa.ArrowException, OSError, ValueError) as exc:
            set_aside.append((path, _set_aside(path, run_dir), error_line(exc, empty="unreadable")))
            continue
        if "harness_version" in table.column_names:
            versions.update(pc.unique(table.column("harness_version")).to_pylist())
        else:
            versions.add(1)  # rows written before the harness had versions
        if set(KEY_READ) <= set(table.column_names):
            keys.append(table.select(list(KEY_READ)).cast(_KEY_SCHEMA))
    old = Path(run_dir) / RESULTS_DIR / DAMAGED_DIR  # where files were set aside before: inside the dataset
    for path in sorted(old.glob("*")) if old.is_dir() else []:
        set_aside.append((path, _set_aside(path, run_dir), "set aside by an earlier version, inside the dataset"))
    if old.is_dir() and not any(old.iterdir()):
        old.rmdir()
    table = pa.concat_tables(keys) if keys else _KEY_SCHEMA.empty_table()
    return Scan(set_aside, versions, table)


SCAN_COLUMNS = (*KEY_READ, "harness_version")
"""The columns :func:`scan_store` reads of each file."""


def _read_keys(path: Path) -> pa.Table:
    """The :data:`SCAN_COLUMNS` of a results file that has them, through one open file (:func:`_read`).

    Reading a part whole decodes every column its footer describes; its footer and these columns cost less than
    half of that, and a resume of a large run opens every part.
    """
    with open(path, "rb") as fh:
        parquet = pq.ParquetFile(fh)
        names = set(parquet.schema_arrow.names)
        return parquet.read(columns=[c for c in SCAN_COLUMNS if c in names])


class ResultStore:
    """Appends rows of one run as atomic part files under ``<run>/results/`` with a fixed schema.

    ``scanned``: the key columns of every row stored when the store was opened (:attr:`Scan.keys`, read under the
    run's lock): then which trials are stored is known without reading the files again, the rows this store
    appends being added as it writes them. ``say`` prints a line for the user (a file set aside; stderr by default).
    """

    def __init__(
        self,
        run_dir: Path | str,
        schema: pa.Schema,
        scanned: pa.Table | None = None,
        say: Callable[[str], None] | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.say = say or _say
        self.set_aside: list[tuple[Path, Path, str]] = []  # (file, where, why) of files set aside by a merge
        self.dir = self.run_dir / RESULTS_DIR
        self.dir.mkdir(parents=True, exist_ok=True)
        self.schema = schema
        self._parts = len(list(self.dir.glob("part-*.parquet")))  # written since the last merge
        self._keys = None if scanned is None else [scanned]  # key columns of every stored row, if known
        self._written: dict[Path, pa.Table] = {}  # the parts this store wrote since the last merge: not read back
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

    def _key_tables(self) -> list[pa.Table]:
        if self._keys is not None:
            return self._keys
        return [_read(p, list(KEY_READ)).cast(_KEY_SCHEMA) for p in sorted(self.dir.glob("*.parquet"))]

    def stored_keys(self) -> set[str]:
        """trial_key of every trial with a row stored, finished or not."""
        return {k for t in self._key_tables() for k in t.column("trial_key").to_pylist()}

    def stored_trials(self, keys: Collection[str]) -> list[tuple[str, str, int]]:
        """(trial key, cell key, seed index) of the stored rows of the trials ``keys``, read from the files (a
        resume reads them only when the store holds trials its plan does not)."""
        wanted, out = set(keys), []
        columns = ["trial_key", "cell_key", "seed_index"]
        for path in sorted(self.dir.glob("*.parquet")):
            if not set(columns) <= set(pq.read_schema(path).names):
                continue
            table = _read(path, columns)
            for key, cell, index in zip(*(table.column(c).to_pylist() for c in columns), strict=True):
                if key in wanted:
                    out.append((key, cell, int(index)))
        return out

    def done_keys(self, retry_errors: bool = False) -> set[str]:
        """trial_key of every trial stored and finished: not an ``infrastructure`` error (retried by a resume).

        ``retry_errors``: no error row counts as finished, whatever its kind.
        """
        tables = self._key_tables()
        if not tables:
            return set()
        table = _dedupe(pa.concat_tables(tables))
        keys, status, kind = (table.column(c).to_pylist() for c in ("trial_key", "status", "error_kind"))
        return {
            k
            for k, s, e in zip(keys, status, kind, strict=True)
            if s != "error" or not (retry_errors or e in RETRIED_KINDS)
        }

    def append(self, rows: list[dict[str, Any]]) -> Path:
        """Write ``rows`` as one new part file, atomically; return its path.

        StoreError naming the column if a row holds one the run's schema does not have (it would be lost).
        """
        names = set(self.schema.names)
        for row in rows:
            extra = sorted(set(row) - names)
            if extra:
                raise StoreError(
                    f"result column {extra[0]!r} is not in the run's schema (declare it in sweep/trial/row.py); "
                    f"row of trial {row.get('trial_key')!r}"
                )
        table = pa.Table.from_pylist([{name: row.get(name) for name in self.schema.names} for row in rows], self.schema)
        path = _atomic_write(table, self.dir / f"part-{uuid.uuid4().hex}.parquet")
        if self._keys is not None:
            self._keys.append(table.select(list(KEY_READ)).cast(_KEY_SCHEMA))
        self._written[path] = table
        self._parts += 1
        if self._parts >= PARTS_PER_CHUNK:
            self.merge_parts()
        return path

    def merge_parts(self) -> Path | None:
        """Merge the part files into one new chunk file (atomically, then remove them); return it (None if no
        part). A crash between the two leaves rows twice, which readers de-duplicate."""
        parts = sorted(self.dir.glob("part-*.parquet"))
        self._parts = 0
        if not parts:
            return None
        table = _dedupe(pa.concat_tables([self._table(p) for p in parts]))
        chunk = _atomic_write(table, self.dir / f"chunk-{uuid.uuid4().hex}.parquet")
        for p in parts:
            p.unlink(missing_ok=True)
        self._written.clear()
        return chunk

    def compact(self) -> Path:
        """Merge every part (and an earlier compacted file) into ``results.parquet``; remove merged parts."""
        parts = sorted(p for p in self.dir.glob("*.parquet"))
        target = self.dir / COMPACT_NAME
        if not parts:
            return target
        table = _dedupe(pa.concat_tables([self._table(p) for p in parts]))
        _atomic_write(table, target)
        for p in parts:
            if p != target:
                p.unlink(missing_ok=True)
        self._parts = 0
        self._written.clear()
        return target

    def _table(self, path: Path) -> pa.Table:
        """A part or chunk's rows in the run's schema: from memory if this store wrote it (reading a one-row part
        back costs milliseconds: its footer describes every column), else from the file. A file that cannot be
        read whole (a page that :func:`scan_store` did not read) is set aside into ``<run>/damaged/``, said with
        ``say`` and kept in :attr:`set_aside`: no rows from it, and a resume runs its trials again."""
        written = self._written.get(path)
        if written is not None:
            return written
        try:
            return _read(path).cast(self.schema)
        except FileNotFoundError:
            raise
        except (pa.ArrowException, OSError, ValueError) as exc:
            why = error_line(exc, empty="unreadable")
            dest = _set_aside(path, self.run_dir)
            self.set_aside.append((path, dest, why))
            self._keys = None  # its trials are no longer stored: the next look at the keys reads the files again
            self.say(f"set aside {path} ({why}) as {dest}: a resume runs its trials again")
            return self.schema.empty_table()


def atomic_write(path: Path, write: Callable[[Path], object]) -> Path:
    """Write ``path`` whole or not at all, durably: ``write`` fills a hidden temporary file beside it, which is
    fsynced, then renamed over ``path`` (readers skip hidden files; a crash leaves the old file or the new)."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    write(tmp)
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return path


def _atomic_write(table: pa.Table, path: Path) -> Path:
    return atomic_write(path, lambda tmp: pq.write_table(table, tmp))


def save_config(run_dir: Path | str, config: dict[str, Any]) -> Path:
    """Write the run's ``config.yaml`` (plain data) atomically and durably; return its path."""
    text = OmegaConf.to_yaml(OmegaConf.create(config))
    return atomic_write(Path(run_dir) / CONFIG_NAME, lambda tmp: tmp.write_text(text))


def _dedupe(table: pa.Table) -> pa.Table:
    """One row per trial_key: a row that ran (ok, fell) over an error row, then the later started_at."""
    keys = table.column("trial_key").to_pylist()
    if len(set(keys)) == len(keys):
        return table
    status = table.column("status").to_pylist()
    started = table.column("started_at").to_pylist()
    best: dict[str, int] = {}
    for i, k in enumerate(keys):
        j = best.get(k)
        if j is None or (status[i] != "error", started[i] or "", i) > (status[j] != "error", started[j] or "", j):
            best[k] = i
    return table.take(sorted(best.values()))


def _say(message: str) -> None:
    sys.stderr.write(f"{message}\n")


def _warn_damaged(path: Path, why: str) -> None:
    sys.stderr.write(
        f"warning: skipped {path}, which cannot be read ({why}); a resume of the run sets it aside and reruns "
        "its trials\n"
    )


def load_results(run_dir: Path | str, on_damaged: Callable[[Path, str], None] | None = _warn_damaged) -> pd.DataFrame:
    """All trials of a run as a DataFrame (one row per trial_key), whether or not the run was compacted.

    A file that cannot be read is skipped and named to ``on_damaged`` (a warning on stderr by default); one
    that a concurrent compaction removes meanwhile makes it list the files again.
    """
    d = Path(run_dir) / RESULTS_DIR
    for _ in range(READ_ATTEMPTS):
        paths = sorted(d.glob("*.parquet")) if d.is_dir() else []
        tables, damaged = [], []
        try:
            for p in paths:
                try:
                    tables.append(_read(p))
                except FileNotFoundError:
                    raise
                except (pa.ArrowException, OSError, ValueError) as exc:
                    damaged.append((p, error_line(exc)))
        except FileNotFoundError:
            continue  # merged into results.parquet by a compaction since the listing: list again
        break
    else:
        raise StoreError(f"{d}: its files kept changing while read ({READ_ATTEMPTS} times); try again")
    for p, why in damaged:
        if on_damaged is not None:
            on_damaged(p, why)
    if not tables:
        what = f" (only unreadable files: {', '.join(p.name for p, _ in damaged)})" if damaged else ""
        raise FileNotFoundError(f"no results in {d}{what} (is {run_dir} a run directory of `python -m sweep`?)")
    schema = tables[0].schema
    return _dedupe(pa.concat_tables([t.cast(schema) if not t.schema.equals(schema) else t for t in tables])).to_pandas()
