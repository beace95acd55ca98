"""What runs in a worker process (loky's or Dask's): one task into its row, and the rows of trials that never
came back. Workers import :func:`trial_entry` by this module's path: keep it a plain module-level function.
"""

from __future__ import annotations

import datetime as dt
import socket
import traceback
from concurrent.futures import BrokenExecutor
from concurrent.futures import CancelledError as FutureCancelled

from sweep.run.grid import Task
from sweep.trial.row import empty_row

try:  # the exception loky raises when a worker process dies
    from joblib.externals.loky.process_executor import TerminatedWorkerError
except ImportError:  # pragma: no cover - joblib without loky
    TerminatedWorkerError = RuntimeError  # type: ignore[misc,assignment]


def worker_lost_errors(dask: bool = False) -> tuple[type[BaseException], ...]:
    """The exceptions by which loky, joblib or (``dask``) Dask say that a trial's worker died, hung or was cancelled.

    Dask's are looked up only for a Dask run: importing ``distributed`` costs a local run most of a second.
    """
    import multiprocessing

    errors: list[type[BaseException]] = [
        TerminatedWorkerError,
        BrokenExecutor,
        TimeoutError,
        multiprocessing.TimeoutError,  # what joblib raises when a result is later than its timeout
        FutureCancelled,
    ]
    if not dask:
        return tuple(errors)
    try:
        from distributed.client import FutureCancelledError
        from distributed.comm.core import CommClosedError
        from distributed.scheduler import KilledWorker

        errors += [KilledWorker, CommClosedError, FutureCancelledError]
    except ImportError:
        pass
    return tuple(errors)


def _error_kind(error: str) -> str:
    name = error.split(":", 1)[0]
    if name == "ConfigError":
        return "config"
    if name == "MemoryError":
        return "infrastructure"
    return "trial"


def _now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")


def trial_entry(task: Task) -> dict:
    """Run in a worker: the row of one trial, with its key, start time and host; exceptions become error rows.

    The task carries the cell's checked spec: nothing is checked again here.
    """
    from sweep.trial.episode import simulate
    from sweep.trial.model import ENGINE_VERSION

    started = _now()
    try:
        row, _ = simulate(task.spec, task.seed)
    except Exception as exc:  # the sweep goes on; the row says what went wrong
        row = empty_row()
        row["error"] = f"{type(exc).__name__}: {exc}\n" + "".join(traceback.format_exception(exc)[-3:])
    if row["status"] == "error" and not row.get("error_kind"):
        row["error_kind"] = _error_kind(str(row["error"]))
    row.update(trial_key=task.key, started_at=started, host=socket.gethostname(), engine_version=ENGINE_VERSION)
    return row


def world_body_length(robot, sim) -> float:
    """Run in a worker: build this robot's world (its joints and URDF checked as the trial will use them) and keep
    it for the worker's trials; the body length it measured, m."""
    from sweep.trial.world import get_world

    return get_world(robot, sim).body_length_m


def lost_row(task: Task, reason: str, what: str = "worker lost") -> dict:
    """The row of a trial that the infrastructure failed: its worker died or hung, or no worker was left."""
    row = empty_row()
    row.update(trial_key=task.key, error=f"{what}: {reason}", error_kind="infrastructure", host="", engine_version="")
    row["started_at"] = _now()
    return row
