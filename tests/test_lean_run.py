"""A plain grid run imports only what it uses, in the sweep's process and in its workers.

Dask's ``distributed``, Optuna, matplotlib and the video stack cost a one-cell run seconds of imports; a run that
uses none of them must not load them. Every Python process of the run (the command line and each loky worker) is
watched by an audit hook installed through ``sitecustomize``, which appends each watched import to a file the
moment it happens: no process has to exit cleanly to be counted.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

UNUSED = ("distributed", "dask", "optuna", "matplotlib", "imageio", "imageio_ffmpeg", "PIL", "pyinstrument")
"""Top-level packages a plain grid run on loky does not use."""
USED = ("pybullet", "numba")
"""Imported by every process that runs a trial: seen in the workers, it proves that they are watched too. The
sweep's process loads the engine only to check a robot when several workers run (an ``n_jobs=1`` run's worker
builds the world and keeps it for its trials), and numba never (it integrates no CPG)."""

HOOK = """
import json, os, sys
_LOG = os.environ["LEAN_RUN_LOG"]
_WATCHED = set(json.loads(os.environ["LEAN_RUN_WATCHED"]))
_SEEN = set()

def _hook(event, args):
    if event != "import":
        return
    top = str(args[0]).split(".", 1)[0]
    if top in _WATCHED and top not in _SEEN:
        _SEEN.add(top)
        with open(_LOG, "a") as fh:
            fh.write(json.dumps({"pid": os.getpid(), "module": top}) + "\\n")

sys.addaudithook(_hook)
"""


def watched_run(tmp_path: Path, *args: str) -> dict[str, set[int]]:
    """Run ``python -m sweep *args`` with every process watched; {module: pids that imported it}."""
    hook_dir = tmp_path / "hook"
    hook_dir.mkdir()
    (hook_dir / "sitecustomize.py").write_text(HOOK)
    log = tmp_path / "imports.jsonl"
    repo = Path(__file__).resolve().parent.parent
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(hook_dir), str(repo), os.environ.get("PYTHONPATH", "")]),
        "LEAN_RUN_LOG": str(log),
        "LEAN_RUN_WATCHED": json.dumps([*UNUSED, *USED]),
    }
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", *args, f"hydra.run.dir={tmp_path / 'run'}", "progress=false"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    seen: dict[str, set[int]] = {}
    for line in log.read_text().splitlines() if log.is_file() else []:
        entry = json.loads(line)
        seen.setdefault(entry["module"], set()).add(entry["pid"])
    return seen


SHORT = ("trial.settle_s=0.1", "trial.duration_s=0.2")


@pytest.mark.parametrize(
    ("args", "workers", "engines"),
    [
        pytest.param(
            ("grid.axes.cpg.omega_stance=[3.5,4.5]", "grid.axes.cpg.omega_swing=[2.5]", "seeds=2", "n_jobs=2"),
            2,
            3,
            id="grid-2-workers",
            marks=pytest.mark.slow,
        ),
        pytest.param(("grid=none", "seeds=1", "n_jobs=1"), 1, 1, id="one-cell-1-worker"),
    ],
)
def test_a_plain_grid_run_imports_no_unused_package_in_any_process(tmp_path, args, workers, engines):
    seen = watched_run(tmp_path, *args, *SHORT)
    # with n_jobs=2 the sweep's process loads the robot once to check it, and each worker; with n_jobs=1 the worker
    # the command line started before composing the run (sweep.run.warm) checked the robot and ran the trial, and
    # none replaced it
    assert len(seen.get("pybullet", set())) == engines, f"processes that loaded the engine: {seen}"
    assert len(seen.get("numba", set())) == workers, f"processes that loaded numba (the workers only): {seen}"
    if workers == 1:
        assert seen["pybullet"] == seen["numba"], f"the one worker, not the sweep's process, loads the engine: {seen}"
    unused = {m: sorted(p) for m, p in seen.items() if m in UNUSED}
    assert not unused, f"a plain grid run imported {unused} (module: pids)"


@pytest.mark.slow
def test_the_watch_sees_an_unused_package_when_a_run_does_use_one(tmp_path):
    """The check can fail: a search run does import Optuna, and the hook reports it."""
    seen = watched_run(tmp_path, "search=random", "search.budget=1", "seeds=1", "n_jobs=1", *SHORT)
    assert "optuna" in seen


TABLE_LIBRARIES = ("pandas", "pyarrow.compute", "pyarrow.parquet")


def test_the_command_line_loads_the_table_libraries_only_when_a_table_is_touched():
    """``import sweep.cli`` leaves pandas and pyarrow's compute and Parquet modules unloaded (0.3 s of a one-cell
    run's start-up, sweep.run.tables); the prefetch loads them all, and the store's names then work."""
    code = f"""
import json, sys
import sweep.cli
before = [m for m in {TABLE_LIBRARIES!r} if m in sys.modules]
from sweep.run import tables
tables.prefetch()
frame = tables.pd.DataFrame({{"a": [1, 2]}})  # waits for the prefetch's import if it is still going
tables._prefetcher.join()
print(json.dumps([before, [m for m in {TABLE_LIBRARIES!r} if m in sys.modules], int(frame["a"].sum())]))
"""
    repo = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(repo), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    before, after, total = json.loads(out.stdout.splitlines()[-1])
    assert before == [], f"import sweep.cli loaded {before}"
    assert after == list(TABLE_LIBRARIES) and total == 3


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="reads a process's descriptors in /proc (Linux)")
def test_the_early_workers_resource_tracker_holds_no_output_of_the_command_and_yields_the_cpu():
    """loky's resource tracker, started aside for the early worker, writes to /dev/null (a caller that reads the
    command's output to its end is not kept waiting by it) at the lowest priority; the worker keeps the output."""
    code = """
import json, os, sys
from sweep.run.warm import start_early
from joblib.externals.loky.backend.resource_tracker import _resource_tracker
assert start_early(["grid=none", "n_jobs=1"])
pid = _resource_tracker._pid
fds = [os.readlink(f"/proc/{pid}/fd/{fd}") for fd in (1, 2)]
print(json.dumps([*fds, os.getpriority(os.PRIO_PROCESS, pid), os.readlink("/proc/self/fd/1")]))
"""
    repo = Path(__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(repo), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    tracker_out, tracker_err, nice, own_out = json.loads(out.stdout.splitlines()[-1])
    assert tracker_out == tracker_err == os.devnull
    assert own_out.startswith("pipe:")  # this process's output is as it was
    assert nice == 19 or nice == os.getpriority(os.PRIO_PROCESS, 0)  # lowered, unless the system refused
