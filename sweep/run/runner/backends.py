"""The backend a sweep runs on: joblib's loky pool on local processes, or a client of an existing Dask cluster."""

from __future__ import annotations

import logging
from contextlib import contextmanager

from joblib import parallel_config

from sweep.config.errors import ConfigError
from sweep.config.schema import BACKENDS
from sweep.run.warm import exit_with_parent


@contextmanager
def backend(name: str, address: str | None = None, n_jobs: int = -1, wait_for_workers: bool = False):
    """The backend for ``name``: loky (yields None), or a Dask client of the cluster at ``address``.

    Dask workers must be single-threaded; a cluster without workers is refused unless ``wait_for_workers``.
    """
    if name not in BACKENDS:
        raise ConfigError(f"backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "loky":
        with parallel_config(backend="loky", n_jobs=n_jobs, initializer=exit_with_parent):
            yield None
        return
    client = _connect(address)
    try:
        _check_workers(client, address, wait_for_workers)
        with _quiet_lost_tasks():
            yield client
    finally:
        client.close(timeout=5)


def _connect(address: str | None):
    """A Dask client of the scheduler at ``address``; ConfigError if there is none."""
    if not address:
        raise ConfigError("dask.address must be the scheduler's address (tcp://host:port) with backend=dask, got null")
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("backend=dask needs dask.distributed: pip install 'cpg-gait-harness[dask]'") from None
    try:
        return Client(address, timeout=10, set_as_default=True)
    except OSError as exc:
        raise ConfigError(f"dask.address: no Dask scheduler answers at {address!r} ({exc})") from None


def _check_workers(client, address: str | None, wait_for_workers: bool) -> None:
    """The cluster has workers (unless ``wait_for_workers``), each with one thread."""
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


@contextmanager
def _quiet_lost_tasks():
    """A worker killed mid-task makes distributed log the lost task from its event loop; the runner reports it
    itself (as a row), so keep those messages out of the user's way."""
    quiet = [logging.getLogger(n) for n in ("tornado.application", "distributed.client")]
    levels = [log.level for log in quiet]
    for log in quiet:
        log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for log, level in zip(quiet, levels, strict=True):
            log.setLevel(level)
