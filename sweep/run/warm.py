"""A local run's worker processes, started before the run is composed, so that their imports overlap the sweep's
own start-up (issue 23: a one-cell look at a gait was mostly waiting, and a short grid lost a sixth of its time).

A loky worker is a fresh Python process: it imports the physics engine, numba and the trial's modules before its
first trial, about a second, which the sweep's process used to wait for after composing and checking the run. The
command line starts them first (:func:`start_early`): for ``n_jobs=1`` the one worker of
:func:`one_worker_executor`, otherwise the pool joblib's ``Parallel`` will use, under the same ``parallel_config``
as :func:`sweep.run.runner.backends.backend` (joblib reuses an executor asked for with the same arguments), in a
thread that :class:`sweep.run.runner.loky.LocalPool` joins (:func:`pool_ready`) before its first trial. This module
imports nothing heavy, so that starting the workers costs the sweep's process almost nothing.
"""

from __future__ import annotations

import os
import threading
import time

_warming: list[threading.Thread] = []  # the thread starting the pool, until LocalPool joins it

PARENT_CHECK_S = 1.0
"""s between two checks, in a loky worker, that the sweep's process is still its parent."""


def exit_with_parent() -> None:
    """loky worker initializer: exit as soon as the sweep's process dies, whatever killed it.

    A loky worker otherwise outlives a SIGKILLed parent until its idle timeout (300 s), holding its memory.
    """
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def one_worker_executor():
    """The executor of an ``n_jobs=1`` run: one loky worker (joblib's reusable executor, not a rival one)."""
    from joblib.executor import get_memmapping_executor

    return get_memmapping_executor(1, initializer=exit_with_parent)


def import_trial_modules() -> None:
    """Run in the worker: import what its first trial needs (the engine, numba's compiled CPG, the trial loop).

    The engine's C code prints its build banner at import: silenced here, or a run refused meanwhile (a typo in a
    key) would print a banner from each early worker above its one-line error.
    """
    quiet = os.open(os.devnull, os.O_WRONLY)
    saved = os.dup(1), os.dup(2)
    try:
        os.dup2(quiet, 1)
        os.dup2(quiet, 2)
        import sweep.run.grid  # noqa: F401 - the task's classes, to unpickle
        import sweep.trial.episode  # noqa: F401 - the engine, numba's compiled CPG, the trial loop
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (quiet, *saved):
            os.close(fd)


def _last(argv: list[str], key: str) -> str | None:
    values = [a.split("=", 1)[1] for a in argv if a.startswith(f"{key}=")]
    return values[-1] if values else None


def _start_pool(n_jobs: int) -> None:
    """In a thread: joblib's loky pool of ``n_jobs`` workers, each having imported the trial's modules."""
    try:
        from joblib import Parallel, delayed, parallel_config

        with parallel_config(backend="loky", n_jobs=n_jobs, initializer=exit_with_parent):
            Parallel(n_jobs=n_jobs, batch_size=1)(delayed(import_trial_modules)() for _ in range(os.cpu_count() or 1))
    except BaseException:  # noqa: BLE001 - a head start only: a pool stopped meanwhile (a refused run) is no error
        pass


def pool_ready() -> None:
    """Wait for the pool :func:`start_early` is starting, if it is (before a ``Parallel`` call uses it)."""
    while _warming:
        _warming.pop().join()


def start_early(argv: list[str]) -> bool:
    """Start the workers of a command line on this machine (not ``backend=dask``, not a help page): ``n_jobs`` as
    it says (absent: -1, conf/config.yaml's); True if started. A run that then turns out otherwise (refused, or
    another ``n_jobs`` from a file) leaves them idle, or replaced, and they exit with this process."""
    if any(a in ("-h", "--help", "--hydra-help") or a.startswith("--") for a in argv):
        return False
    if _last(argv, "backend") not in (None, "loky"):
        return False
    try:
        n_jobs = int(_last(argv, "n_jobs") or -1)
    except ValueError:
        return False  # the command line's check says what is wrong with it
    if n_jobs == 1:
        one_worker_executor().submit(import_trial_modules)
    elif n_jobs > 1 or n_jobs == -1:
        thread = threading.Thread(target=_start_pool, args=(n_jobs,), name="start-pool", daemon=True)
        thread.start()
        _warming.append(thread)
    else:
        return False
    return True
