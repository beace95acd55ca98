"""Trials as the futures of an existing Dask cluster's client, at most one per worker thread in flight.

The scheduler moves the trials of a lost worker to another; a trial that kills three workers is ``KilledWorker``
and is run again alone at the end, as on loky (it may only have shared a worker with a killer). A trial not back
after ``trial_timeout_s`` is cancelled. With no worker left the runner says so every :data:`SAY_EVERY_S` and, after
``trial_timeout_s`` without one, ends the unfinished trials as error rows (or, with ``wait_for_workers``, waits for
one). joblib's own Dask backend would wait for a worker forever.
"""

from __future__ import annotations

import math
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from sweep.config.errors import error_line
from sweep.run.grid import Task
from sweep.run.runner.worker import lost_row, trial_entry

SAY_EVERY_S = 5.0
"""s between two lines saying that no Dask worker is connected (the longest the sweep stays silent then)."""
POLL_S = 1.0
"""s between two looks at the Dask cluster (worker count, finished futures, deadlines)."""
SETTLE_MIN_S = 2.0
"""s the suspects' pass waits at least after it ended a trial (a cancelled copy of it may still start)."""
SETTLE_S = 10.0
"""s the suspects' pass waits at most, after it ended a trial, for the nannies to bring the workers back."""


@dataclass
class _Flight:
    """One pass's trials: those not submitted yet, the futures in flight, and the clock of the cluster's idle time."""

    pending: list[Task]  # popped from the end: in order
    running: dict = field(default_factory=dict)  # future -> (task, deadline on time.monotonic())
    idle_since: float | None = None  # when the cluster was last seen with a worker thread, if it has none now
    said: float = -math.inf  # when the user was last told that no worker is connected
    last: float = field(default_factory=time.monotonic)  # the last look at the cluster
    peak: int = 0  # the most worker threads seen

    @classmethod
    def of(cls, tasks: list[Task]) -> _Flight:
        return cls(list(reversed(tasks)))


class DaskRunner:
    """Runs tasks on the cluster of ``client``; :attr:`lost_workers` and :attr:`stranded` count as on
    :class:`~sweep.run.runner.TrialRunner`."""

    def __init__(self, client, timeout_s: float, wait_for_workers: bool, say: Callable[[str], None]) -> None:
        self.client = client
        self.timeout_s = timeout_s
        self.wait_for_workers = wait_for_workers
        self.say = say
        self.lost_workers = 0
        self.stranded = 0

    def run(self, tasks: list[Task], lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """All tasks in parallel, then the suspects (trials the scheduler gave up on) again, one at a time.

        Only a trial that kills its worker when alone becomes an error row.
        """
        suspects: list[Task] = []
        stranded = self.stranded
        yield from self._main_pass(tasks, lost, suspects)
        if self.stranded > stranded:  # the cluster had no worker for trial_timeout_s: not a second wait
            for task in suspects:
                yield lost_row(task, "no Dask worker was left to rerun it alone", what="not run")
            self.stranded += len(suspects)
            return
        yield from self._suspects_pass(suspects, lost)

    # ------------------------------------------------------------------------------------------ the two passes
    def _main_pass(
        self, tasks: list[Task], lost: tuple[type[BaseException], ...], suspects: list[Task]
    ) -> Iterator[dict]:
        """As many trials in flight as the cluster has worker threads; those it gives up on go to ``suspects``."""
        from distributed.scheduler import KilledWorker

        flight = _Flight.of(tasks)
        try:
            while flight.pending or flight.running:
                _, threads = self._look(flight)
                now = time.monotonic()
                ended = self._without_workers(flight, threads, now)
                if ended is not None:
                    yield from ended
                    return
                self._submit(flight, threads, now)
                finished = self._finished(flight)
                for fut in [f for f in finished if _killed(f, KilledWorker)]:
                    task, _ = flight.running.pop(fut)
                    self.lost_workers += 1
                    suspects.append(task)
                yield from self._rows(flight, [f for f in finished if f in flight.running], lost)
                yield from self._overdue(flight, time.monotonic())
        finally:
            self._cancel(flight)

    def _suspects_pass(self, tasks: list[Task], lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """One trial at a time. When the worker that ran it leaves while others stay, the trial killed it (an error
        row), and the next waits SETTLE_MIN_S, then until the workers are back (at most SETTLE_S), for a cancelled
        copy that may still run. One client on the cluster is assumed.
        """
        flight = _Flight.of(tasks)
        host: str | None = None  # the worker that runs the trial in flight
        ended = -math.inf  # when a trial was last ended by us (killed its worker, timed out)
        try:
            while flight.pending or flight.running:
                workers, threads = self._look(flight)
                if flight.running:
                    ((fut, (task, _)),) = flight.running.items()
                    if host is not None and host not in workers and workers:  # alone on the cluster: it killed it
                        fut.cancel()
                        flight.running, host, ended = {}, None, time.monotonic()
                        self.lost_workers += 1
                        yield lost_row(task, "its worker died while it ran alone on the cluster (a KilledWorker rerun)")
                    else:
                        host = self._host_of(fut.key) or host
                now = time.monotonic()
                stranded = self._without_workers(flight, threads, now)
                if stranded is not None:
                    yield from stranded
                    return
                settling = now < ended + SETTLE_MIN_S or (threads < flight.peak and now < ended + SETTLE_S)
                if not settling and self._submit(flight, min(threads, 1), now):
                    host = None  # a new trial: where the last one ran says nothing of it
                yield from self._rows(flight, self._finished(flight), lost)
                now = time.monotonic()
                timed_out = self._overdue(flight, now)
                if timed_out:
                    host, ended = None, now
                    yield from timed_out
        finally:
            self._cancel(flight)

    # ------------------------------------------------------------------------------------------ the shared core
    def _look(self, flight: _Flight) -> tuple[dict[str, int], int]:
        """The cluster's workers now with their threads, and the threads in all (none if the scheduler is silent)."""
        try:
            workers = {str(k): int(v) for k, v in self.client.nthreads(callback_timeout=POLL_S * 5).items()}
        except Exception:  # noqa: BLE001 - a scheduler that does not answer is a cluster without workers
            workers = {}
        threads = sum(workers.values())
        flight.peak = max(flight.peak, threads)
        return workers, threads

    def _host_of(self, key: str) -> str | None:
        """The worker that the scheduler has the task ``key`` on now, if any."""
        try:
            processing = self.client.processing()
        except Exception:  # noqa: BLE001 - not known this time; the next look may say
            return None
        return next((str(w) for w, keys in processing.items() if key in keys), None)

    def _without_workers(self, flight: _Flight, threads: int, now: float) -> list[dict] | None:
        """Keep the idle clock: time without a worker is not a trial's time; say so every SAY_EVERY_S.

        After ``trial_timeout_s`` without a worker (unless ``wait_for_workers``): the error rows of every trial not
        finished, which ends the pass; else None.
        """
        if threads == 0:
            flight.idle_since = now if flight.idle_since is None else flight.idle_since
            waited = now - flight.idle_since
            for fut, (task, deadline) in flight.running.items():
                flight.running[fut] = (task, deadline + (now - flight.last))
            if waited >= self.timeout_s and not self.wait_for_workers:
                return self._strand(
                    flight, f"no Dask worker connected for {waited:.0f} s (trial_timeout_s={self.timeout_s:g})"
                )
            if now - flight.said >= SAY_EVERY_S:
                flight.said = now
                self._say_idle(waited)
        else:
            if flight.idle_since is not None:
                self.say(f"{threads} Dask worker thread(s) connected again: the sweep goes on")
            flight.idle_since, flight.said = None, -math.inf
        flight.last = now
        return None

    def _say_idle(self, waited: float) -> None:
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

    def _strand(self, flight: _Flight, why: str) -> list[dict]:
        """End every trial of the pass not finished (in flight, then not submitted) as a ``not run`` row."""
        self.client.cancel(list(flight.running))
        tasks = [task for task, _ in flight.running.values()] + list(reversed(flight.pending))
        self.stranded += len(tasks)
        flight.running, flight.pending = {}, []
        return [lost_row(task, why, what="not run") for task in tasks]

    def _submit(self, flight: _Flight, room: int, now: float) -> bool:
        """Submit pending trials until ``room`` are in flight; whether any was."""
        submitted = False
        while flight.pending and len(flight.running) < room:
            task = flight.pending.pop()
            fut = self.client.submit(trial_entry, task, pure=False, key=f"trial-{task.key}-{uuid.uuid4().hex[:8]}")
            flight.running[fut] = (task, now + self.timeout_s)
            submitted = True
        return submitted

    def _finished(self, flight: _Flight) -> set:
        """The futures in flight that finish within POLL_S (or, with none in flight, none after POLL_S)."""
        from distributed import wait

        if not flight.running:
            time.sleep(POLL_S)
            return set()
        try:
            finished, _ = wait(list(flight.running), timeout=POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:  # none finished within POLL_S (distributed raises rather than returns)
            return set()
        return finished

    def _rows(self, flight: _Flight, finished, lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """The rows of the ``finished`` futures; one whose result died with its worker stays in flight."""
        for fut in finished:
            task, deadline = flight.running.pop(fut)
            row = self._dask_row(fut, task, lost)
            if row is None:  # its result died with its worker before we read it: the scheduler reruns it
                flight.running[fut] = (task, deadline)
                continue
            yield row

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

    def _overdue(self, flight: _Flight, now: float) -> list[dict]:
        """Cancel the trials in flight past their deadline; their ``timeout`` rows."""
        rows = []
        for fut, (task, deadline) in list(flight.running.items()):
            if now > deadline:
                del flight.running[fut]
                fut.cancel()
                self.lost_workers += 1
                why = f"TimeoutError: not back after trial_timeout_s={self.timeout_s:g} s"
                rows.append(lost_row(task, why, what="timeout"))
        return rows

    def _cancel(self, flight: _Flight) -> None:
        """Stopped (Ctrl-C, SIGTERM, an error) or ended: the cluster must not go on with our trials."""
        if flight.running:
            self.client.cancel(list(flight.running))


def _killed(fut, killed_worker: type[BaseException]) -> bool:
    """Whether a finished Dask future failed because the scheduler gave up on the workers it killed."""
    try:
        return fut.status == "error" and isinstance(fut.exception(timeout=POLL_S * 5), killed_worker)
    except Exception:  # noqa: BLE001 - a future the client cannot read is not a suspect; its row says why
        return False
