"""Plain helpers shared by the tests (fixtures are in conftest.py): values from the project's own conf/."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from contextlib import contextmanager, suppress
from pathlib import Path

import yaml
from omegaconf import OmegaConf

import cpg
from sweep import compose_config
from sweep.config.compose import CONF_DIR, gait_coupling
from sweep.config.identity import HARNESS_VERSION, cell_trials, config_hash, physical_config

__all__ = [
    "BITTLE",
    "defined_trial_key",
    "key_of",
    "FAST_LINK",
    "LOSSY_LINK",
    "SKIP_ALLOWANCE",
    "ANY_MOTORS",
    "TINY",
    "gait_coupling",
    "local_cluster",
    "replay",
    "resolved_config",
    "same_row",
    "sigkill_sweep_after",
    "store_row",
    "stall_meter",
    "stored_parts",
    "sweep",
    "table1",
    "table1_mapping",
    "wait_for_parts",
    "wait_until",
]

BITTLE = ("robot=bittle", "grid=none")
"""Overrides of the Bittle's default config: one cell, no grid."""
ANY_MOTORS = ("robot.feasibility.envelope_exceeded_max=1", "robot.feasibility.range_exceeded_max=1")
"""Feasibility judged with no envelope limit: the paper's Laikago model is outside Unitree's envelope in every cell,
so a test of what a best cell is used for (best.yaml, plots, reruns, suites) sweeps it with these."""
TINY = (
    "grid.axes.cpg.omega_stance=[3.5,4.5]",
    "grid.axes.cpg.omega_swing=[2.5]",
    "seeds=2",
    "trial.settle_s=0.2",
    "trial.duration_s=0.5",
    "progress=false",
    *ANY_MOTORS,
)
"""A sweep of 2 cells x 2 seeds of short trials: seconds through the command line."""


def table1(**changes) -> cpg.HopfParams:
    """The paper's Table I network (``conf/cpg/table1.yaml``), with ``changes``."""
    data = yaml.safe_load((CONF_DIR / "cpg" / "table1.yaml").read_text())
    names = {f.name for f in dataclasses.fields(cpg.HopfParams)}
    return cpg.HopfParams(**{**{k: v for k, v in data.items() if k in names}, **changes})


def table1_mapping(**changes) -> cpg.MappingParams:
    """The paper's Table I mapping (``conf/mapping/table1.yaml``), with ``changes``."""
    data = yaml.safe_load((CONF_DIR / "mapping" / "table1.yaml").read_text())
    return cpg.MappingParams(**{**data, **changes})


def store_row(key: str, **changes) -> dict:
    """A row the run store takes: an empty trial row (an error with no text) of trial ``key`` in cell ``c``, at
    this harness's version, with ``changes``."""
    from sweep.config.identity import HARNESS_VERSION
    from sweep.trial.row import empty_row

    identity = {"trial_key": key, "cell_key": "c", "seed": 1, "seed_index": 0, "harness_version": HARNESS_VERSION}
    return {**empty_row(), **identity, **changes}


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


POLL_S = 0.02
"""s between two looks of :func:`wait_until`."""


def wait_until(predicate: Callable[[], object], timeout_s: float, what: str | Callable[[], str]) -> object:
    """Poll ``predicate`` until it returns something true, and return that; AssertionError saying ``what`` it waited
    for (a string, or a function giving one then) once ``timeout_s`` has passed. For tests that wait on another
    thread or process: a deadline, never a fixed sleep."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() >= deadline:
            raise AssertionError(f"waited {timeout_s:g} s for {what() if callable(what) else what}")
        time.sleep(POLL_S)


SKIP_ALLOWANCE = 3
"""Frames a replay's stream may skip beyond what the measured stalls of a loaded machine explain (stalls below
:func:`stall_meter`'s threshold that add up within a tick)."""


@dataclasses.dataclass
class Stalls:
    """How long this process was kept from running while a :func:`stall_meter` watched, in stalls of at least
    ``threshold_s`` (s each)."""

    threshold_s: float
    durations: list[float] = dataclasses.field(default_factory=list)

    def frames_lost(self, rate_hz: float) -> int:
        """The most frames a stream at ``rate_hz`` can have had to skip because of these stalls: each stall of d s
        makes it late for at most ceil(d x rate) frames, and one more (a tick it straddles)."""
        return sum(math.ceil(d * rate_hz) + 1 for d in self.durations)

    @property
    def longest_s(self) -> float:
        return max(self.durations, default=0.0)


@contextmanager
def stall_meter(threshold_s: float = 0.008):
    """Measure the stalls of this process (a loaded machine descheduling it): a thread that wakes every ms records
    each gap between two wake-ups longer than ``threshold_s``. Timing bounds of a test can then allow what the
    machine took and still fail when the code under test is slow by itself. The default is above Python's 5 ms
    switch interval: another thread's own work is not a stall."""
    stalls, stop = Stalls(threshold_s), threading.Event()

    def watch() -> None:
        last = time.monotonic()
        while not stop.wait(0.001):
            now = time.monotonic()
            if now - last > threshold_s:
                stalls.durations.append(now - last)
            last = now

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        yield stalls
    finally:
        stop.set()
        thread.join()


def stored_parts(run: Path) -> int:
    """How many trial part files the run directory holds (written one per finished trial, merged at the end)."""
    return len(list((run / "results").glob("part-*.parquet")))


def wait_for_parts(run: Path, n: int, timeout_s: float, proc: subprocess.Popen | None = None) -> None:
    """Until the run directory holds ``n`` stored trial parts; AssertionError after ``timeout_s``, or at once if the
    sweep ``proc`` ended first."""

    def stored() -> bool:
        if proc is not None and proc.poll() is not None and stored_parts(run) < n:
            raise AssertionError(
                f"the sweep ended (exit {proc.returncode}) with {stored_parts(run)} of {n} parts stored"
            )
        return stored_parts(run) >= n

    wait_until(stored, timeout_s, lambda: f"{n} stored trial parts in {run}, found {stored_parts(run)}")


def sigkill_sweep_after(run: Path, args, n: int, timeout_s: float) -> None:
    """``python -m sweep *args`` into ``run``, SIGKILLed (its whole process group) once ``n`` trials are stored."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "sweep", *args, f"hydra.run.dir={run}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        wait_for_parts(run, n, timeout_s, proc)
    finally:
        with suppress(ProcessLookupError):  # it ended by itself (the caller's check says why that is wrong)
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def sweep(run: Path, *args: str, expect: int | None = 0, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m sweep *args`` into ``run`` (its ``hydra.run.dir``), its output captured; asserts that it exits
    with ``expect`` (None: any status, the caller checks)."""
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", *args, f"hydra.run.dir={run}"], capture_output=True, text=True, timeout=timeout
    )
    if expect is not None:
        assert proc.returncode == expect, proc.stdout + proc.stderr
    return proc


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
        query_timeout_s=2.0,
        query_attempts=2,
        skill_timeout_s=1.0,
        echo_timeout_s=2.0,
        silence_limit_s=4.0,
        rest_timeout_s=0.3,
    )


FAST_LINK = _fast_link()
"""Link timeouts short enough for tests against a fake board on a pty (the real ones wait for a reboot), but waits
for a reply (query, echo) longer than a loaded machine's stalls: a board that answers must not seem silent."""
LOSSY_LINK = dataclasses.replace(FAST_LINK, query_timeout_s=0.3, echo_timeout_s=0.3, silence_limit_s=0.8)
"""FAST_LINK for the tests of a board that does not answer: a query or echo waited 0.3 s, silence ends it at 0.8 s."""


def replay(config_file: Path, port: str, *extra: str, on_tick=None, timing=None) -> int:
    """``bittle replay config_file --port port *extra`` with :data:`FAST_LINK` timeouts (or ``timing``); its exit
    status."""
    from bittle import cli

    return cli.main(["replay", str(config_file), "--port", port, *extra], timing=timing or FAST_LINK, on_tick=on_tick)


def defined_trial_key(trial_cfg: dict, seed: int, model: str = "") -> str:
    """A trial's key as its definition says, written out apart from the code's recipe (the stored runs' keys)."""
    config = physical_config(trial_cfg)
    return config_hash({"config": config, "seed": int(seed), "model": model, "harness": HARNESS_VERSION})


def key_of(trial_cfg: dict, seed_index: int = 0, model: str = "") -> str:
    """The key of trial ``seed_index`` of the cell ``trial_cfg``, by the recipe grids and searches use."""
    return cell_trials(trial_cfg, range(seed_index, seed_index + 1), model)[1][0][1]
