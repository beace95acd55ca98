"""The one local worker of an ``n_jobs=1`` run, started before the run is composed, so that its imports overlap
the sweep's own start-up (a one-cell look at a gait is otherwise mostly waiting).

A loky worker is a fresh Python process: it imports the physics engine, numba and the trial's modules before its
first trial, which the sweep's process would otherwise wait for after composing and checking the run. The
command line starts it first (:func:`start_early`) and :class:`sweep.run.runner.loky.LocalPool` then takes the
same executor (:func:`one_worker_executor`: joblib reuses an executor asked for with the same arguments). This
module imports nothing heavy, so that starting the worker costs the sweep's process almost nothing.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Iterator

PARENT_CHECK_S = 1.0
"""s between two checks, in a loky worker, that the sweep's process is still its parent."""


def exit_with_parent() -> None:
    """loky worker initializer: exit as soon as the sweep's process dies, whatever killed it.

    A loky worker otherwise outlives a SIGKILLed parent until its idle timeout, holding its memory.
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
    """Run in the worker: import what its first trial needs (the engine, the trial loop) and load numba's compiled CPG.

    The engine's C code prints its build banner at import: silenced here, or a run refused meanwhile (a typo in a
    key) would print a banner from each early worker above its one-line error.
    """
    with _output_to_devnull():
        import sweep.run.grid  # noqa: F401 - the task's classes, to unpickle
        import sweep.trial.episode  # noqa: F401 - the engine, the trial loop
        from cpg.network import warm_up

        warm_up()  # numba's compiled CPG, read from its cache, not at the first trial


@contextlib.contextmanager
def _output_to_devnull() -> Iterator[None]:
    """File descriptors 1 and 2 on /dev/null meanwhile (C code's output, and what a child process inherits), then
    back as they were."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    null = os.open(os.devnull, os.O_WRONLY)
    saved = os.dup(1), os.dup(2)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (null, *saved):
            os.close(fd)


def _last(argv: list[str], key: str) -> str | None:
    values = [a.split("=", 1)[1] for a in argv if a.startswith(f"{key}=")]
    return values[-1] if values else None


def start_early(argv: list[str]) -> bool:
    """Start the worker of a command line that says ``n_jobs=1`` locally (not ``backend=dask``, not a
    help page); True if started. A run that then turns out otherwise (refused, or another ``n_jobs`` from a file)
    leaves it idle: it exits with this process."""
    if any(a in ("-h", "--help", "--hydra-help") or a.startswith("--") for a in argv):
        return False
    if _last(argv, "n_jobs") != "1" or _last(argv, "backend") not in (None, "loky"):
        return False
    _start_tracker_aside()
    one_worker_executor().submit(import_trial_modules)
    return True


TRACKER_NICE = 19
"""Niceness of loky's resource tracker when the command line starts the worker early (the lowest priority)."""


def _start_tracker_aside() -> None:
    """Start loky's resource tracker (the process that cleans up shared memory a crash leaves) before the worker,
    with no terminal and at the lowest priority.

    loky starts it beside its first worker, and it imports joblib while the worker imports the engine and this
    process composes the run: one process more than a small machine has cores, on a one-cell run's critical path
    (docs/results/bench.md). After its start it only waits for messages. Its standard output and error are
    /dev/null: it would otherwise hold the command's own (a pipe that a caller reads to its end) open until it
    exits, which a tracker at the lowest priority on a busy machine does late. It exits when this process's end
    closes its pipe. Best effort: a system that refuses the priority leaves it as it is.
    """
    from joblib.externals.loky.backend.resource_tracker import _resource_tracker

    with _output_to_devnull():
        _resource_tracker.ensure_running()  # inherits 1 and 2 as they are now
    pid = getattr(_resource_tracker, "_pid", None)  # loky's (and multiprocessing's) tracker keeps its pid here
    if pid and hasattr(os, "setpriority"):  # POSIX
        with contextlib.suppress(OSError):
            os.setpriority(os.PRIO_PROCESS, pid, TRACKER_NICE)
