"""Parallel execution of trials with joblib: local worker processes (loky) or an existing Dask cluster.

Rows stream back as trials finish. Whatever a trial does to its worker, the sweep goes on and never hangs:
- an exception inside a trial becomes an ``error`` row in the worker (:func:`trial_entry`);
- a trial that kills its worker process (or runs past ``trial_timeout_s``) breaks joblib's call. The runner then
  reruns, one at a time in a fresh worker, only the trials that were dispatched but had not come back (at most
  a few), and the rest in parallel again. A trial that breaks its worker when alone becomes an ``error`` row.
joblib's timeout also covers the case of a Dask cluster that stops answering.
"""

from __future__ import annotations

import datetime as dt
import logging
import socket
import traceback
from collections.abc import Iterator
from contextlib import contextmanager

from joblib import Parallel, delayed, parallel_config

from .errors import ConfigError
from .grid import Task
from .row import empty_row
from .schema import BACKENDS

try:  # the exception loky raises when a worker process dies
    from joblib.externals.loky.process_executor import TerminatedWorkerError
except ImportError:  # pragma: no cover - joblib without loky
    TerminatedWorkerError = RuntimeError  # type: ignore[misc,assignment]
from concurrent.futures import BrokenExecutor
from concurrent.futures import CancelledError as FutureCancelled


def _worker_lost_errors() -> tuple[type[BaseException], ...]:
    import multiprocessing

    errors: list[type[BaseException]] = [
        TerminatedWorkerError,
        BrokenExecutor,
        TimeoutError,
        multiprocessing.TimeoutError,  # what joblib raises when a result is later than its timeout
        FutureCancelled,
    ]
    try:
        from distributed.client import FutureCancelledError
        from distributed.comm.core import CommClosedError
        from distributed.scheduler import KilledWorker

        errors += [KilledWorker, CommClosedError, FutureCancelledError]
    except ImportError:
        pass
    return tuple(errors)


def trial_entry(task: Task) -> dict:
    """Run in a worker: the row of one trial, with its key, start time and host; exceptions become error rows.

    The task carries the cell's checked spec: nothing is checked again here.
    """
    from .sim import ENGINE_VERSION  # the engine is imported in the worker, on its first trial
    from .trial import simulate

    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")
    try:
        row, _ = simulate(task.spec, task.seed)
    except Exception as exc:  # the sweep goes on; the row says what went wrong
        row = empty_row()
        row["error"] = f"{type(exc).__name__}: {exc}\n" + "".join(traceback.format_exception(exc)[-3:])
    row.update(trial_key=task.key, started_at=started, host=socket.gethostname(), engine_version=ENGINE_VERSION)
    return row


def lost_row(task: Task, reason: str) -> dict:
    """The row of a trial whose worker process died (or hung) while running it alone."""
    row = empty_row()
    row.update(trial_key=task.key, error=f"worker lost: {reason}", host="", engine_version="")
    row["started_at"] = dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")
    return row


@contextmanager
def backend(name: str, address: str | None = None, n_jobs: int = -1):
    """joblib's backend for ``name``: loky, or Dask on the cluster at ``address`` (single-threaded workers)."""
    if name not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "loky":
        with parallel_config(backend="loky", n_jobs=n_jobs):
            yield None
        return
    if not address:
        raise ConfigError("dask.address must be the scheduler's address (tcp://host:port) with backend=dask, got null")
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("backend=dask needs dask.distributed: pip install 'cpg-gait-harness[dask]'") from None
    try:
        client = Client(address, timeout=10, set_as_default=True)
    except OSError as exc:
        raise ConfigError(f"dask.address: no Dask scheduler answers at {address!r} ({exc})") from None
    try:
        workers = client.scheduler_info().get("workers", {})
        if not workers:
            raise ConfigError(f"dask.address: the cluster at {address!r} has no workers")
        threaded = [w for w, info in workers.items() if info.get("nthreads", 1) != 1]
        if threaded:
            raise ConfigError(
                f"dask workers must be single-threaded (dask worker --nthreads 1): the physics engine holds the GIL "
                f"and a client cannot be shared by threads; got {len(threaded)} worker(s) with more threads"
            )
        # A worker killed mid-task makes distributed log the lost task from its event loop (and joblib wait
        # for it); the runner handles that itself, so keep those messages out of the user's way.
        quiet = [logging.getLogger(n) for n in ("tornado.application", "distributed.client")]
        levels = [log.level for log in quiet]
        for log in quiet:
            log.setLevel(logging.CRITICAL)
        try:
            with parallel_config(backend="dask"):
                yield client
        finally:
            for log, level in zip(quiet, levels, strict=True):
                log.setLevel(level)
    finally:
        client.close()


class TrialRunner:
    """Runs tasks through joblib on the current backend and yields their rows as they finish."""

    def __init__(self, n_jobs: int = -1, timeout_s: float | None = None, client=None) -> None:
        self.n_jobs = n_jobs
        self.timeout_s = timeout_s
        self.client = client  # a distributed.Client when the backend is Dask
        self.lost_workers = 0

    def _parallel(self, tasks: list[Task], dispatched: set[str], n_jobs: int | None = None) -> Iterator[dict]:
        def feed():
            for task in tasks:
                dispatched.add(task.key)
                yield delayed(trial_entry)(task)

        par = Parallel(
            n_jobs=n_jobs or self.n_jobs, return_as="generator_unordered", timeout=self.timeout_s, batch_size=1
        )
        return par(feed())

    def run(self, tasks: list[Task]) -> Iterator[dict]:
        lost = _worker_lost_errors()
        if self.n_jobs == 1 and self.client is None:
            yield from self._one_worker(tasks, lost)
            return
        remaining = list(tasks)
        while remaining:
            dispatched: set[str] = set()
            done: set[str] = set()
            try:
                for row in self._parallel(remaining, dispatched):
                    done.add(row["trial_key"])
                    yield row
                return
            except lost as exc:
                self.lost_workers += 1
                reason = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".strip()
            suspects = [t for t in remaining if t.key in dispatched and t.key not in done]
            remaining = [t for t in remaining if t.key not in dispatched]
            for task in suspects:
                yield self._alone(task, reason, lost)

    def _one_worker(self, tasks: list[Task], lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """n_jobs=1: one trial at a time in one worker process (joblib's loky executor), not in this process.

        joblib runs n_jobs=1 in the calling process, where a trial that kills its process would end the sweep,
        and every resume after it. Here such a trial is an error row and a fresh worker takes the next one.
        """
        from joblib.executor import get_memmapping_executor  # joblib's own reusable executor, not a rival one

        executor = get_memmapping_executor(1)
        for task in tasks:
            try:
                yield executor.submit(trial_entry, task).result(timeout=self.timeout_s)
            except lost as exc:
                self.lost_workers += 1
                yield lost_row(task, f"{type(exc).__name__} (one trial at a time, n_jobs=1)")
                executor = get_memmapping_executor(1)  # the broken one is replaced by a fresh worker

    def _alone(self, task: Task, reason: str, lost: tuple[type[BaseException], ...]) -> dict:
        """Rerun one suspect by itself in a worker: its own row, or an error row if it breaks its worker again.

        On Dask the task is submitted through the client itself: its future raises KilledWorker as soon as the
        scheduler gives up on it, where joblib's Dask backend would wait for the timeout.
        """
        try:
            if self.client is not None:
                return self.client.submit(trial_entry, task, pure=False).result(timeout=self.timeout_s)
            return list(self._parallel([task], set(), n_jobs=2))[0]
        except lost as exc:
            self.lost_workers += 1
            return lost_row(task, f"{type(exc).__name__} ({reason})")
