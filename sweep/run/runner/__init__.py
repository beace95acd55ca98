"""Parallel execution of trials: local worker processes (joblib's loky) or the futures of an existing Dask cluster.

Rows stream back as trials finish. Whatever a trial does to its worker, the sweep goes on and never waits
without bound (every row of a failure says its kind, :data:`sweep.trial.row.ERROR_KINDS`):
- an exception inside a trial becomes an ``error`` row in the worker (:func:`~sweep.run.runner.worker.trial_entry`);
- on loky, a trial that kills its worker process or runs past ``trial_timeout_s`` is rerun alone, and is an
  ``infrastructure`` error row if it breaks its worker again (:mod:`sweep.run.runner.loky`);
- on Dask, a trial the scheduler gives up on is rerun alone at the end, a trial past ``trial_timeout_s`` is
  cancelled, and with no worker left the unfinished trials end as error rows (:mod:`sweep.run.runner.dask`).

Modules: ``worker`` (what runs in a worker process), ``loky`` (the local pool), ``dask`` (the cluster's passes),
``backends`` (which of the two a sweep runs on).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator

from sweep.run.grid import Task
from sweep.run.runner.backends import backend
from sweep.run.runner.dask import DaskRunner
from sweep.run.runner.loky import LocalPool, stop_workers
from sweep.run.runner.worker import lost_row, trial_entry, worker_lost_errors


def _say(message: str) -> None:
    sys.stderr.write(message + "\n")


class TrialRunner:
    """Runs tasks on the current backend and yields their rows as they finish.

    ``say`` prints a line to the user (the Dask runner says when it has no worker); ``wait_for_workers``: with
    no Dask worker left, wait for one instead of ending after ``timeout_s``. :attr:`lost_workers` counts the workers
    that trials broke; :attr:`stranded` the trials that ended as error rows because no worker was left.
    """

    def __init__(
        self,
        n_jobs: int = -1,
        timeout_s: float | None = None,
        client=None,  # a distributed.Client when the backend is Dask
        wait_for_workers: bool = False,
        say: Callable[[str], None] = _say,
    ) -> None:
        self._dask = client is not None
        self._on: LocalPool | DaskRunner = (
            LocalPool(n_jobs, timeout_s) if client is None else DaskRunner(client, timeout_s, wait_for_workers, say)
        )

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

    @property
    def lost_workers(self) -> int:
        return self._on.lost_workers

    @property
    def stranded(self) -> int:
        return self._on.stranded

    def run(self, tasks: list[Task]) -> Iterator[dict]:
        """The rows of ``tasks``, in the order they finish."""
        return self._on.run(tasks, worker_lost_errors(dask=self._dask))


__all__ = ["TrialRunner", "backend", "lost_row", "stop_workers", "trial_entry"]
