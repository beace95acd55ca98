"""Trials on local worker processes (joblib's loky), rows streamed back as they finish.

A trial that kills its worker process (or runs past ``trial_timeout_s``) breaks joblib's call. The pool then
reruns, one at a time in a fresh worker, only the trials that were dispatched but had not come back (at most a
few), and the rest in parallel again. A trial that breaks its worker when alone becomes an ``infrastructure`` error
row. loky workers exit within a second of the sweep's process dying (even by SIGKILL).
"""

from __future__ import annotations

from collections.abc import Iterator

from joblib import Parallel, delayed

from sweep.config.errors import error_line
from sweep.run.grid import Task
from sweep.run.runner.worker import lost_row, trial_entry, worker_lost_errors, world_body_length
from sweep.run.warm import one_worker_executor


class LocalPool:
    """``n_jobs`` loky workers; :attr:`lost_workers` counts the workers that trials broke (died or timed out)."""

    stranded = 0  # a local pool always has a worker: no trial ends for the want of one

    def __init__(self, n_jobs: int = -1, timeout_s: float | None = None) -> None:
        self.n_jobs = n_jobs
        self.timeout_s = timeout_s
        self.lost_workers = 0

    def run(self, tasks: list[Task], lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """The rows of ``tasks`` as they finish; ``lost``: the exceptions that say a worker was lost."""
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

    def _parallel(self, tasks: list[Task], dispatched: set[str], n_jobs: int | None = None) -> Iterator[dict]:
        def feed():
            for task in tasks:
                dispatched.add(task.key)
                yield delayed(trial_entry)(task)

        par = Parallel(
            n_jobs=n_jobs or self.n_jobs, return_as="generator_unordered", timeout=self.timeout_s, batch_size=1
        )
        return par(feed())

    def _one_worker(self, tasks: list[Task], lost: tuple[type[BaseException], ...]) -> Iterator[dict]:
        """n_jobs=1: one trial at a time in one worker process (joblib's loky executor), not in this process.

        joblib runs n_jobs=1 in the calling process, where a trial that kills its process would end the sweep,
        and every resume after it. Here such a trial is an error row and a fresh worker takes the next one.
        """
        ex = one_worker_executor()  # the worker the command line started early, if it did
        try:
            for task in tasks:
                try:
                    yield ex.submit(trial_entry, task).result(timeout=self.timeout_s)
                except lost as exc:
                    self.lost_workers += 1
                    yield lost_row(task, f"{type(exc).__name__} (one trial at a time, n_jobs=1)")
                    ex = one_worker_executor()  # the broken one is replaced by a fresh worker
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


def measure_in_worker(robot, sim, timeout_s: float | None = None) -> float:
    """The body length (m) of a robot's world, built by the one worker of an ``n_jobs=1`` run, which keeps the
    world for its trials: the sweep's process never loads the robot (on a one-cell run's critical path, while the
    worker is idle). A robot that cannot be built raises its error here as in-process
    planning would; a worker that is lost, or takes longer than ``timeout_s`` (a trial's timeout), is stopped and
    the check is made in this process."""
    ex = one_worker_executor()
    try:
        return ex.submit(world_body_length, robot, sim).result(timeout=timeout_s)
    except worker_lost_errors():
        ex.shutdown(wait=False, kill_workers=True)  # the trials get a fresh worker, not this one
        from sweep.trial.world import measure_body

        return measure_body(robot, sim)


def stop_workers() -> None:
    """Kill the local worker processes now (the sweep is stopping): none goes on with a trial nobody will read."""
    from joblib.externals.loky import reusable_executor

    executor = getattr(reusable_executor, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=False, kill_workers=True)
