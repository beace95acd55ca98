"""Plain helpers shared by the tests (fixtures are in conftest.py): values from the project's own conf/."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import yaml
from omegaconf import OmegaConf

import cpg
from sweep import compose_config
from sweep.config.compose import CONF_DIR, gait_coupling

__all__ = [
    "FAST_LINK",
    "gait_coupling",
    "local_cluster",
    "resolved_config",
    "same_row",
    "sigkill_sweep_after",
    "table1",
    "table1_mapping",
    "wait_for_parts",
]


def table1(**changes) -> cpg.HopfParams:
    """The paper's Table I network (``conf/cpg/table1.yaml``), with ``changes``."""
    data = yaml.safe_load((CONF_DIR / "cpg" / "table1.yaml").read_text())
    names = {f.name for f in dataclasses.fields(cpg.HopfParams)}
    return cpg.HopfParams(**{**{k: v for k, v in data.items() if k in names}, **changes})


def table1_mapping(**changes) -> cpg.MappingParams:
    """The paper's Table I mapping (``conf/mapping/table1.yaml``), with ``changes``."""
    data = yaml.safe_load((CONF_DIR / "mapping" / "table1.yaml").read_text())
    return cpg.MappingParams(**{**data, **changes})


def same_row(a: dict, b: dict, ignore: tuple[str, ...] = ("wall_s",)) -> bool:
    """Two trial rows equal in every column but ``ignore`` (NaN equals NaN), and both ran: status ok or fell."""
    assert a["status"] in ("ok", "fell") and b["status"] in ("ok", "fell"), (a["error"], b["error"])
    for k in a:
        if k in ignore:
            continue
        x, y = a[k], b[k]
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y:
            return False
    return True


@contextmanager
def local_cluster(n_workers: int = 2):
    """A Dask cluster on loopback, one thread a worker, whose nannies restart killed workers for good, as
    ``dask worker`` nannies do (a LocalCluster otherwise closes a nanny whose worker is still down
    ``distributed.deploy.lost-worker-timeout`` after a death)."""
    import dask
    import distributed

    with dask.config.set({"distributed.deploy.lost-worker-timeout": "1h"}):
        cluster = distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            worker_dashboard_address=None,
        )
        try:
            yield cluster
        finally:
            cluster.close()


def wait_for_parts(run: Path, n: int, timeout_s: float) -> None:
    """Until the run directory holds ``n`` stored trial parts, or ``timeout_s`` has passed (the caller checks)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and len(list((run / "results").glob("part-*.parquet"))) < n:
        time.sleep(0.05)


def sigkill_sweep_after(run: Path, args, n: int, timeout_s: float) -> None:
    """``python -m sweep *args`` into ``run``, SIGKILLed (its whole process group) once ``n`` trials are stored."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "sweep", *args, f"hydra.run.dir={run}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    wait_for_parts(run, n, timeout_s)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def resolved_config(path: Path, overrides, run_keys: bool = True) -> Path:
    """Write the resolved config of ``overrides`` to ``path`` as a run's best.yaml is written: with the top-level
    keys a run carries (``defaults``, an unresolvable ``hydra`` section, which a reader must ignore)."""
    data = yaml.safe_load(OmegaConf.to_yaml(compose_config(list(overrides)), resolve=True))
    if run_keys:
        data["defaults"] = ["base_config", "_self_"]
        data["hydra"] = {"run": {"dir": "outputs/${now:%Y-%m-%d}"}}
    path.write_text(yaml.safe_dump(data))
    return path


def _fast_link():
    from bittle.link import LinkTiming

    return LinkTiming(
        boot_timeout_s=0.2,
        query_timeout_s=0.3,
        query_attempts=2,
        skill_timeout_s=1.0,
        echo_timeout_s=0.3,
        silence_limit_s=0.8,
        rest_timeout_s=0.3,
    )


FAST_LINK = _fast_link()
"""Link timeouts short enough for tests against a fake board on a pty (the real ones wait for a reboot)."""
