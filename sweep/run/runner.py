"""Parallel execution of trials: local worker processes (joblib's loky) or the futures of an existing Dask cluster.

Rows stream back as trials finish. Whatever a trial does to its worker, the sweep goes on and never waits
without bound (every row of a failure says its kind, :data:`sweep.trial.row.ERROR_KINDS`):
- an exception inside a trial becomes an ``error`` row in the worker (:func:`trial_entry`);
- on loky, a trial that kills its worker process (or runs past ``trial_timeout_s``) breaks joblib's call. The
  runner then reruns, one at a time in a fresh worker, only the trials that were dispatched but had not come back
  (at most a few), and the rest in parallel again. A trial that breaks its worker when alone becomes an
  ``infrastructure`` error row. loky workers exit within a second of the sweep's process dying (even by SIGKILL).
- on Dask, trials are the client's futures, at most one per worker thread in flight: the scheduler moves the
  trials of a lost worker to another (a trial that kills three workers is ``KilledWorker``, and is run again
  alone at the end, as on loky: it may only have shared a worker with a killer), a trial not back
  after ``trial_timeout_s`` is cancelled, and with no worker left the runner says so every
  :data:`SAY_EVERY_S` and, after ``trial_timeout_s`` without one, ends the unfinished trials as error rows
  (or, with ``wait_for_workers``, waits for one). joblib's own Dask backend would wait for a worker forever.
"""

from __future__ import annotations

import datetime as dt
import logging
import math
import os
import socket
import sys
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from joblib import Parallel, delayed, parallel_config

from sweep.config.errors import ConfigError, error_line
from sweep.config.schema import BACKENDS
from sweep.run.grid import Task
from sweep.trial.row import empty_row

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


SAY_EVERY_S = 5.0
"""s between two lines saying that no Dask worker is connected (the longest the sweep stays silent then)."""
POLL_S = 1.0
"""s between two looks at the Dask cluster (worker count, finished futures, deadlines)."""
SETTLE_MIN_S = 2.0
"""s the suspects' pass waits at least after it ended a trial (a cancelled copy of it may still start)."""
SETTLE_S = 10.0
"""s the suspects' pass waits at most, after it ended a trial, for the nannies to bring the workers back."""
PARENT_CHECK_S = 1.0
"""s between two checks, in a loky worker, that the sweep's process is still its parent."""


def _exit_with_parent() -> None:
    """loky worker initializer: exit as soon as the sweep's process dies, whatever killed it.

    A loky worker otherwise outlives a SIGKILLed parent until its idle timeout (300 s), holding its memory.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _error_kind(error: str) -> str:
    name = error.split(":", 1)[0]
    if name == "ConfigError":
        return "config"
    if name == "MemoryError":
        return "infrastructure"
    return "trial"


def trial_entry(task: Task) -> dict:
    """Run in a worker: the row of one trial, with its key, start time and host; exceptions become error rows.

    The task carries the cell's checked spec: nothing is checked again here.
    """
    from sweep.trial.episode import simulate
    from sweep.trial.model import ENGINE_VERSION

    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")
    try:
        row, _ = simulate(task.spec, task.seed)
    except Exception as exc:  # the sweep goes on; the row says what went wrong
        row = empty_row()
        row["error"] = f"{type(exc).__name__}: {exc}\n" + "".join(traceback.format_exception(exc)[-3:])
    if row["status"] == "error" and not row.get("error_kind"):
        row["error_kind"] = _error_kind(str(row["error"]))
    row.update(trial_key=task.key, started_at=started, host=socket.gethostname(), engine_version=ENGINE_VERSION)
    return row


def lost_row(task: Task, reason: str, what: str = "worker lost") -> dict:
    """The row of a trial that the infrastructure failed: its worker died or hung, or no worker was left."""
    row = empty_row()
    row.update(trial_key=task.key, error=f"{what}: {reason}", error_kind="infrastructure", host="", engine_version="")
    row["started_at"] = dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")
    return row


@contextmanager
def backend(name: str, address: str | None = None, n_jobs: int = -1, wait_for_workers: bool = False):
    """The backend for ``name``: loky (yields None), or a Dask client of the cluster at ``address``.

    Dask workers must be single-threaded; a cluster without workers is refused unless ``wait_for_workers``.
    """
    if name not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "loky":
        with parallel_config(backend="loky", n_jobs=n_jobs, initializer=_exit_with_parent):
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
        if not workers and not wait_for_workers:
            raise ConfigError(
                f"dask.address: the cluster at {address!r} has no workers (wait_for_workers=true waits for one)"
            )
        threaded = [w for w, info in workers.items() if info.get("nthreads", 1) != 1]
        if threaded:
            raise ConfigError(
                f"dask workers must be single-threaded (dask worker --nthreads 1): the physics engine holds the GIL "
                f"and a client cannot be shared by threads; got {len(threaded)} worker(s) with more threads"
            )
        # A worker killed mid-task makes distributed log the lost task from its event loop; the runner reports
        # it itself (as a row), so keep those messages out of the user's way.
        quiet = [logging.getLogger(n) for n in ("tornado.application", "distributed.client")]
        levels = [log.level for log in quiet]
        for log in quiet:
            log.setLevel(logging.CRITICAL)
        try:
            yield client
        finally:
            for log, level in zip(quiet, levels, strict=True):
                log.setLevel(level)
    finally:
        client.close(timeout=5)


def _say(message: str) -> None:
    sys.stderr.write(message + "\n")


class TrialRunner:
    """Runs tasks on the current backend and yields their rows as they finish.

    ``say`` prints a line to the user (the Dask runner says when it has no worker); ``wait_for_workers``: with
    no Dask worker left, wait for one instead of ending after ``timeout_s``. :attr:`stranded` counts the trials
    that ended as error rows because no worker was left.
    """

    def __init__(
        self,
        n_jobs: int = -1,
        timeout_s: float | None = None,
        client=None,
        wait_for_workers: bool = False,
        say: Callable[[str], None] = _say,
    ) -> None:
        self.n_jobs = n_jobs
        self.timeout_s = timeout_s
        self.client = client  # a distributed.Client when the backend is Dask
        self.wait_for_workers = wait_for_workers
        self.say = say
        self.lost_workers = 0
        self.stranded = 0

    @classmethod
    def for_sweep(cls, cfg, client=None, say: Callable[[str], None] = _say) -> TrialRunner:
        """The runner a sweep's config asks for: ``n_jobs``, ``trial_timeout_s``, ``wait_for_workers``."""
        return cls(
            n_jobs=int(cfg.n_jobs),
            timeout_s=float(cfg.trial_timeout_s),
            client=client,
            wait_for_workers=bool(cfg.wait_for_workers),
            say=say,
        )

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
        if self.client is not None:
            yield from self._dask(tasks, lost)
            return
        if self.n_jobs == 1:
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
                reason = error_line(exc)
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

        def executor():
            return get_memmapping_executor(1, initializer=_exit_with_parent)

        ex = executor()
        try:
            for task in tasks:
                try:
                    yield ex.submit(trial_entry, task).result(timeout=self.timeout_s)
                except lost as exc:
                    self.lost_workers += 1
                    yield lost_row(task, f"{type(exc).__name__} (one trial at a time, n_jobs=1)")
                    ex = executor()  # the broken one is replaced by a fresh worker
        except (KeyboardInterrupt, GeneratorExit):  # stopped: the worker must not go on with a trial
            ex.shutdown(wait=False, kill_workers=True)
            raise

    def _alone(self, task: Task, reason: str, lost: tuple[type[BaseException], ...]) -> dict:
        """Rerun one suspect by itself in a worker: its own row, or an error row if it breaks its worker again."""
        try:
            return list(self._parallel([task], set(), n_jobs=2))[0]
        except lost as exc:
            self.lost_workers += 1
            return lost_row(task, f"{type(exc).__name__} ({reason})")

    def _workers(self) -> dict[str, int]:
        """The Dask cluster's workers now and their threads; none if its scheduler does not answer."""
        try:
            return {str(k): int(v) for k, v in self.client.nthreads(callback_timeout=POLL_S * 5).items()}
        except Exception:  # noqa: BLE001 - a scheduler that does not answer is a cluster without workers
            return {}

    def _host_of(self, key: str) -> str | None:
        """The worker that the scheduler has the task ``key`` on now, if any."""
        try:
            processing = self.client.processing()
        except Exception:  # noqa: BLE001 - not known this time; the next look may say
            return None
        return next((str(w) for w, keys in processing.items() if key in keys), None)

    def _dask(self, tasks: list[Task], lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """Tasks as futures of the client, at most one per worker thread in flight; see the module's docstring.

        A trial that the scheduler gives up on (``KilledWorker``) may only have shared a worker with the trial
        that killed it: such suspects are run again at the end, one at a time on the cluster, and only a trial
        that kills its worker when alone becomes an error row.
        """
        suspects: list[Task] = []
        stranded = self.stranded
        yield from self._dask_pass(tasks, lost, suspects)
        if self.stranded > stranded:  # the cluster had no worker for trial_timeout_s: not a second wait
            for task in suspects:
                yield lost_row(task, "no Dask worker was left to rerun it alone", what="not run")
            self.stranded += len(suspects)
            return
        yield from self._dask_pass(suspects, lost, None)

    def _dask_pass(
        self, tasks: list[Task], lost: tuple[type[BaseException], ...], suspects: list[Task] | None
    ) -> Iterator[dict]:
        """One pass over ``tasks``: with a ``suspects`` list, trials the scheduler gave up on go there, not to a row.

        Without one (the suspects' pass): one trial at a time; when the worker that ran it leaves while others stay,
        the trial killed it (an error row), and the next waits SETTLE_MIN_S, then until the workers are back (at
        most SETTLE_S), for a cancelled copy that may still run. One client on the cluster is assumed there.
        """
        from distributed import wait
        from distributed.scheduler import KilledWorker

        pending = list(reversed(tasks))  # popped from the end: in order
        running: dict = {}  # future -> (task, deadline on time.monotonic())
        idle_since: float | None = None
        said = -math.inf
        last = time.monotonic()
        peak = 0  # the most worker threads seen
        host: str | None = None  # the suspects' pass: the worker that runs the trial in flight
        ended = -math.inf  # the suspects' pass: when a trial was last ended by us (killed its worker, timed out)
        try:
            while pending or running:
                workers = self._workers()
                threads = sum(workers.values())
                if suspects is None and running:
                    ((fut, (task, _)),) = running.items()
                    if host is not None and host not in workers and workers:  # alone on the cluster: it killed it
                        fut.cancel()
                        running, host, ended = {}, None, time.monotonic()
                        self.lost_workers += 1
                        yield lost_row(task, "its worker died while it ran alone on the cluster (a KilledWorker rerun)")
                    else:
                        host = self._host_of(fut.key) or host
                peak = max(peak, threads)
                now = time.monotonic()
                if threads == 0:
                    idle_since = now if idle_since is None else idle_since
                    waited = now - idle_since
                    for fut, (task, deadline) in running.items():  # time without a worker is not a trial's time
                        running[fut] = (task, deadline + (now - last))
                    if waited >= self.timeout_s and not self.wait_for_workers:
                        why = f"no Dask worker connected for {waited:.0f} s (trial_timeout_s={self.timeout_s:g})"
                        self.client.cancel(list(running))
                        for task, _ in running.values():
                            yield lost_row(task, why, what="not run")
                        for task in reversed(pending):
                            yield lost_row(task, why, what="not run")
                        self.stranded += len(running) + len(pending)
                        running, pending = {}, []
                        return
                    if now - said >= SAY_EVERY_S:
                        said = now
                        if self.wait_for_workers:
                            self.say(
                                f"waiting for a Dask worker: none connected for {waited:.0f} s "
                                "(wait_for_workers=true; Ctrl-C stops, keeping the finished trials)"
                            )
                        else:
                            self.say(
                                f"no Dask worker connected for {waited:.0f} s: the sweep ends in "
                                f"{self.timeout_s - waited:.0f} s (trial_timeout_s) unless one joins"
                            )
                else:
                    if idle_since is not None:
                        self.say(f"{threads} Dask worker thread(s) connected again: the sweep goes on")
                    idle_since, said = None, -math.inf
                last = now
                room = threads if suspects is not None else min(threads, 1)
                if suspects is None and (now < ended + SETTLE_MIN_S or (threads < peak and now < ended + SETTLE_S)):
                    room = 0
                while pending and len(running) < room:
                    task, host = pending.pop(), None  # a new trial: where the last one ran says nothing of it
                    fut = self.client.submit(
                        trial_entry, task, pure=False, key=f"trial-{task.key}-{uuid.uuid4().hex[:8]}"
                    )
                    running[fut] = (task, now + self.timeout_s)
                if running:
                    try:
                        finished, _ = wait(list(running), timeout=POLL_S, return_when="FIRST_COMPLETED")
                    except TimeoutError:  # none finished within POLL_S (distributed raises rather than returns)
                        finished = set()
                else:
                    finished = set()
                    time.sleep(POLL_S)
                for fut in finished:
                    task, deadline = running.pop(fut)
                    if suspects is not None and _killed(fut, KilledWorker):
                        self.lost_workers += 1
                        suspects.append(task)
                        continue
                    row = self._dask_row(fut, task, lost)
                    if row is None:  # its result died with its worker before we read it: the scheduler reruns it
                        running[fut] = (task, deadline)
                        continue
                    yield row
                now = time.monotonic()
                for fut, (task, deadline) in list(running.items()):
                    if now > deadline:
                        del running[fut]
                        fut.cancel()
                        host, ended = None, now
                        self.lost_workers += 1
                        yield lost_row(
                            task, f"TimeoutError: not back after trial_timeout_s={self.timeout_s:g} s", what="timeout"
                        )
        finally:
            if running:  # stopped (Ctrl-C, SIGTERM, an error): the cluster must not go on with our trials
                self.client.cancel(list(running))

    def _dask_row(self, fut, task: Task, lost: tuple[type[BaseException], ...]) -> dict | None:
        """The row of a finished future; None if its result cannot be read now (lost with its worker)."""
        try:
            return fut.result(timeout=POLL_S * 5)
        except TimeoutError:  # not the trial's (it catches its own): the result is not reachable; deadline bounds it
            return None
        except lost as exc:
            self.lost_workers += 1
            return lost_row(task, error_line(exc))
        except Exception as exc:  # noqa: BLE001 - the future failed outside the trial (pickling, the cluster)
            self.lost_workers += 1
            return lost_row(task, f"{type(exc).__name__}: {exc}", what="failed on the cluster")


def _killed(fut, killed_worker: type[BaseException]) -> bool:
    """Whether a finished Dask future failed because the scheduler gave up on the workers it killed."""
    try:
        return fut.status == "error" and isinstance(fut.exception(timeout=POLL_S * 5), killed_worker)
    except Exception:  # noqa: BLE001 - a future the client cannot read is not a suspect; its row says why
        return False


def stop_workers() -> None:
    """Kill the local worker processes now (the sweep is stopping): none goes on with a trial nobody will read."""
    from joblib.externals.loky import reusable_executor

    executor = getattr(reusable_executor, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)
