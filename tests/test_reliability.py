"""What the harness guarantees when things go wrong: lost Dask workers, retries, damaged files, grids
that grow, concurrent resumes, signals and bad input. Each test fails if its guarantee is broken."""

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest
import yaml
from support import TINY, local_cluster, store_row, sweep, wait_for_parts, wait_until

from sweep.config.errors import ConfigError
from sweep.run.store import DAMAGED_DIR, LOCK_NAME, ResultStore, load_results, run_lock, run_schema, scan_store


def run_cli(*args: str, timeout: float = 180, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd or os.getcwd()
    )


def one_line(stderr: str) -> str:
    # the physics engine prints its build time on every start
    lines = [ln for ln in stderr.splitlines() if ln.strip() and "build time:" not in ln]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("tiny") / "run"
    sweep(run, *TINY)
    return run


@pytest.fixture
def run_copy(tiny_run, tmp_path) -> Path:
    return Path(shutil.copytree(tiny_run, tmp_path / "run"))


# ---------------------------------------------------------------- 1. Dask: every worker killed, or none yet
@pytest.fixture(params=[2])
def cluster(request):
    pytest.importorskip("distributed")
    with local_cluster(request.param) as c:
        yield c


def kill_every_worker(cluster) -> None:
    """SIGKILL each worker process, its nanny told not to start another: the cluster has no worker left."""
    for nanny in list(cluster.workers.values()):
        nanny.close_gracefully()
        os.kill(nanny.pid, signal.SIGKILL)


@pytest.mark.slow
def test_a_dask_sweep_whose_workers_are_all_killed_ends_within_the_timeout_and_resume_reruns_them(tmp_path, cluster):
    # a timeout well above a fresh worker's first trial (imports, world) on a loaded machine, else every trial
    # becomes an infrastructure row; the bound below stays relative to the timeout
    run, timeout_s = tmp_path / "run", 20
    args = [
        "grid.axes.cpg.omega_stance=2.0:4.5:0.5",
        "grid.axes.cpg.omega_swing=[2.5,3.5]",
        "seeds=2",
        "trial.settle_s=0.2",
        "trial.duration_s=4",
        "progress=false",
        "backend=dask",
        f"dask.address={cluster.scheduler_address}",
        f"trial_timeout_s={timeout_s}",
    ]
    proc = subprocess.Popen(
        [sys.executable, "-m", "sweep", *args, f"hydra.run.dir={run}"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_parts(run, 2, 60, proc)
    kill_every_worker(cluster)
    killed = time.monotonic()
    out, err = proc.communicate(timeout=timeout_s + 30)
    ended_after = time.monotonic() - killed
    print(f"the sweep ended {ended_after:.1f} s after its last worker was killed (trial_timeout_s={timeout_s})")
    assert proc.returncode == 1, out + err
    assert ended_after < timeout_s + 8, f"ended {ended_after:.1f} s after the last worker died"
    assert "no Dask worker connected for" in err and "trials were not run" in err
    df = load_results(run)
    assert len(df) == 24, "every trial has a row: finished, or an error row saying why not"
    unfinished = df[df["status"] == "error"]
    assert len(unfinished) >= 1 and (unfinished["error_kind"] == "infrastructure").all()
    assert 2 <= (df["status"] != "error").sum() < 24
    # a resume (here on local workers) reruns exactly the trials the cluster lost
    resumed = sweep(tmp_path / "ignored", *args[:-3], f"resume={run}")
    n = len(unfinished)
    assert f"{n} run now, {n} of them retried, {24 - n} already done" in resumed.stdout
    assert (load_results(run)["status"] != "error").all()


@pytest.mark.slow
@pytest.mark.parametrize("cluster", [0], indirect=True)  # a scheduler without workers
def test_with_wait_for_workers_a_dask_sweep_waits_saying_so_and_goes_on_when_a_worker_joins(tmp_path, cluster):
    refused = run_cli(
        "sweep",
        *TINY,
        "backend=dask",
        f"dask.address={cluster.scheduler_address}",
        f"hydra.run.dir={tmp_path / 'refused'}",
    )
    assert refused.returncode == 2 and "has no workers" in one_line(refused.stderr)
    assert not (tmp_path / "refused").exists(), "a refused Dask run leaves no folder"
    # long enough for the first trial on a worker that has just started (its imports) on a loaded machine
    timeout_s = 8
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sweep",
            *TINY,
            "backend=dask",
            f"dask.address={cluster.scheduler_address}",
            "wait_for_workers=true",
            f"trial_timeout_s={timeout_s}",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []

    def read_stderr() -> None:
        for line in iter(proc.stderr.readline, ""):
            lines.append(line)

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()

    def waited_s() -> float:
        """The longest wait the sweep has said ("waiting for a Dask worker: none connected for 10 s ...")."""
        said = [re.search(r"waiting for a Dask worker: none connected for (\d+) s", line) for line in lines]
        return max((float(m[1]) for m in said if m), default=-1.0)

    # the sweep's start-up (imports, compose) takes seconds on a loaded machine
    wait_until(
        lambda: waited_s() > timeout_s or proc.poll() is not None,
        90 + 2 * timeout_s,
        lambda: f"the sweep to say it has waited past trial_timeout_s={timeout_s}; it said: {''.join(lines)}",
    )
    # it has waited past trial_timeout_s without ending, saying so
    assert waited_s() > timeout_s and proc.poll() is None, "".join(lines)
    cluster.scale(1)
    out = proc.stdout.read()
    proc.wait(timeout=60)
    reader.join(timeout=10)
    assert proc.returncode == 0, out + "".join(lines)
    df = load_results(tmp_path / "run")
    assert (df["status"] != "error").all(), df.loc[df["status"] == "error", "error"].tolist()


# ---------------------------------------------------------------- 2. what a resume retries
def test_resume_retries_lost_and_timed_out_trials_not_those_that_raised_unless_asked(tmp_path):
    store = ResultStore(tmp_path, run_schema({}))
    lost = {**store_row("lost"), "error": "worker lost: KilledWorker", "error_kind": "infrastructure"}
    raised = {**store_row("raised"), "error": "ValueError: bad gait", "error_kind": "trial"}
    ok = {**store_row("ok"), "status": "ok", "started_at": "2026-01-01T00:00:00"}
    store.append([lost, raised, ok])
    assert store.done_keys() == {"raised", "ok"}
    assert store.done_keys(retry_errors=True) == {"ok"}
    # the retry's row replaces the error row, in whichever file order they are read
    store.append([{**store_row("lost"), "status": "ok", "started_at": "2026-01-01T00:00:01"}])
    store.compact()
    store.append([{**lost, "started_at": "2026-01-01T00:00:02"}])  # a later failure never hides a success
    df = load_results(tmp_path)
    assert len(df) == 3 and df.set_index("trial_key").loc["lost", "status"] == "ok"
    assert store.done_keys() == {"raised", "ok", "lost"}


@pytest.mark.slow
def test_raised_trials_are_kept_by_resume_and_rerun_with_retry_errors(tmp_path):
    run = tmp_path / "run"
    first = sweep(run, *TINY, "+grid.axes.trial.fault=[none,raise]")
    assert "errors 4" in first.stdout
    assert (load_results(run).query("status == 'error'")["error_kind"] == "trial").all()
    again = sweep(tmp_path / "x", *TINY, "+grid.axes.trial.fault=[none,raise]", f"resume={run}")
    assert "0 run now, 8 already done" in again.stdout
    retried = sweep(tmp_path / "x", *TINY, "+grid.axes.trial.fault=[none,raise]", "retry_errors=true", f"resume={run}")
    assert "4 run now, 4 of them retried, 4 already done" in retried.stdout


# ---------------------------------------------------------------- 3. damaged files
def truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def test_a_damaged_part_is_named_and_skipped_by_readers_and_set_aside_by_the_sweep(tmp_path, capsys):
    store = ResultStore(tmp_path, run_schema({}))
    store.append([store_row("a")])
    bad = store.append([store_row("b")])
    truncate(bad)
    df = load_results(tmp_path)
    assert list(df["trial_key"]) == ["a"]
    assert f"skipped {bad}" in capsys.readouterr().err
    moved = scan_store(tmp_path).set_aside
    assert [(p, d.parent.name) for p, d, _ in moved] == [(bad, DAMAGED_DIR)] and moved[0][1].is_file()
    assert not bad.exists() and ResultStore(tmp_path, run_schema({})).done_keys() == {"a"}


@pytest.mark.slow
def test_a_damaged_compacted_file_is_set_aside_and_its_trials_rerun_and_analysis_names_a_damaged_part(run_copy):
    truncate(run_copy / "results" / "results.parquet")
    proc = sweep(run_copy.parent / "x", *TINY, f"resume={run_copy}")
    assert "set aside" in proc.stderr and "results.parquet" in proc.stderr
    assert "4 run now, 0 already done" in proc.stdout
    assert (run_copy / DAMAGED_DIR / "results.parquet").is_file()  # outside the dataset
    (run_copy / "results" / "part-broken.parquet").write_bytes(b"PAR1 not a parquet file")
    for tool in ("analysis.heatmap", "analysis.best"):
        shown = run_cli(tool, str(run_copy))
        assert shown.returncode in (0, 1) and "Traceback" not in shown.stderr, shown.stderr
        assert "part-broken.parquet" in shown.stderr and "skipped" in shown.stderr


# ---------------------------------------------------------------- 6. a grid that grows, resumed by its first command
@pytest.mark.slow
def test_a_grown_grid_resumed_with_its_first_command_keeps_every_axis_in_the_runs_config(run_copy):
    grown = sweep(run_copy.parent / "x", *TINY, "+grid.axes.mapping.hip_range=[0.25,0.35]", f"resume={run_copy}")
    assert "4 run now, 4 already done" in grown.stdout
    again = sweep(run_copy.parent / "x", *TINY, f"resume={run_copy}")
    assert "0 run now, 4 already done" in again.stdout
    axes = yaml.safe_load((run_copy / "config.yaml").read_text())["grid"]["axes"]
    assert axes["mapping"]["hip_range"] == [0.25, 0.35] and axes["cpg"]["omega_stance"] == [3.5, 4.5]
    heat = run_cli("analysis.heatmap", str(run_copy))
    assert heat.returncode == 0, heat.stderr
    table = pd.read_csv(run_copy / "heatmap_trot_distance_m.csv")
    assert len(table) == 4 and set(table["mapping.hip_range"]) == {0.25, 0.35} and (table["seeds"] == 2).all()
    best = run_cli("analysis.best", str(run_copy))
    assert best.returncode == 0 and "hip_range=" in best.stdout, best.stderr


@pytest.mark.slow
def test_analysis_refuses_rows_that_differ_in_a_key_the_grid_does_not_list(run_copy):
    from analysis.run import RunError, load_run

    df = load_results(run_copy)
    store_dir = run_copy / "results"
    other = df.assign(
        **{"mapping.hip_range": 0.35, "cell_key": df["cell_key"] + "x", "trial_key": df["trial_key"] + "x"}
    )
    other.to_parquet(store_dir / "part-other.parquet", index=False)
    with pytest.raises(RunError, match=r"rows differ in mapping.hip_range, which config.yaml does not list"):
        load_run(run_copy)


# ---------------------------------------------------------------- 7. two sweeps on one run
@pytest.mark.slow
def test_a_second_sweep_on_a_locked_run_is_refused_naming_the_holder(run_copy):
    with run_lock(run_copy):
        proc = run_cli("sweep", *TINY, f"resume={run_copy}")
    assert proc.returncode == 2
    assert f"being written by another sweep (pid {os.getpid()}" in one_line(proc.stderr)
    assert not (run_copy / LOCK_NAME).exists()


def test_a_lock_left_by_a_dead_process_is_taken_over_and_a_held_one_is_refused(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / LOCK_NAME).write_text(f"{dead.pid}\n")
    with run_lock(tmp_path) as path:
        assert path.read_text() == f"{os.getpid()}\n"
        holder = subprocess.run(
            [sys.executable, "-c", f"from sweep.run.store import run_lock\nwith run_lock({str(tmp_path)!r}): pass"],
            capture_output=True,
            text=True,
        )
        assert holder.returncode != 0 and f"pid {os.getpid()}" in holder.stderr


def test_compaction_never_breaks_a_concurrent_reader(tmp_path):
    store = ResultStore(tmp_path, run_schema({}))
    store.append([store_row("k0")])
    errors, counts, stop = [], [], threading.Event()

    def read():
        while not stop.is_set():
            try:
                counts.append(len(load_results(tmp_path)))
            except Exception as exc:  # noqa: BLE001 - the test records what a reader would have seen
                errors.append(exc)

    reader = threading.Thread(target=read)
    reader.start()
    for i in range(1, 60):
        store.append([store_row(f"k{i}")])
        if i % 3 == 0:
            store.compact()
    stop.set()
    reader.join()
    assert not errors, errors[:1]
    assert len(counts) > 10 and counts == sorted(counts), "a reader never sees fewer rows than before"


# ---------------------------------------------------------------- 8. signals, OS errors and bad input
def children(pid: int) -> list[psutil.Process]:
    return psutil.Process(pid).children(recursive=True)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_a_stopped_sweep_leaves_no_worker_running_and_says_so_in_one_line(tmp_path, sig):
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sweep",
            "grid.axes.cpg.omega_stance=2.0:4.5:0.5",
            "grid.axes.cpg.omega_swing=[3.0]",
            "seeds=2",
            "trial.duration_s=4",
            "n_jobs=2",
            "progress=false",
            f"hydra.run.dir={run}",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_parts(run, 1, 60, proc)
    workers = children(proc.pid)
    assert workers, "loky workers must be running"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    gone, alive = psutil.wait_procs(workers, timeout=5)
    assert not alive, f"{len(alive)} workers still running 5 s after {sig.name}"
    if sig == signal.SIGKILL:
        return  # the workers notice that their parent is gone (within a second) and exit
    assert proc.returncode == {signal.SIGTERM: 143, signal.SIGINT: 130}[sig]
    line = one_line(err)
    assert line.startswith({signal.SIGTERM: "terminated (SIGTERM)", signal.SIGINT: "interrupted"}[sig])
    assert f"resume={run}" in line
    if sig != signal.SIGTERM:
        return
    resumed = sweep(
        tmp_path / "x",
        "grid.axes.cpg.omega_stance=2.0:4.5:0.5",
        "grid.axes.cpg.omega_swing=[3.0]",
        "seeds=2",
        "trial.duration_s=4",
        "progress=false",
        f"resume={run}",
    )
    assert "already done" in resumed.stdout


@pytest.mark.slow
def test_a_disk_that_refuses_a_write_is_one_line_naming_the_file(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "results").write_text("a file where the results folder goes")
    proc = run_cli("sweep", *TINY, f"hydra.run.dir={run}")
    assert proc.returncode == 1
    assert str(run / "results") in one_line(proc.stderr)


def test_a_trial_that_cannot_end_within_the_timeout_is_refused_with_the_bound():
    from sweep import compose_config
    from sweep.run.grid_run import plan_sweep

    with pytest.raises(
        ConfigError, match=r"trial.duration_s must be at most 4.5 s with trial_timeout_s=2.4 .* got 1e\+09"
    ):
        plan_sweep(compose_config(["grid=none", "trial.duration_s=1e9", "trial_timeout_s=2.4", "trial.settle_s=0.5"]))
    # the bound: (settle + duration) / sim.dt steps at 500 steps/s within the timeout (Laikago, sim.dt = 1/240 s)
    plan_sweep(compose_config(["grid=none", "trial.duration_s=4.5", "trial_timeout_s=2.4", "trial.settle_s=0.5"]))


def test_replay_refuses_a_duration_beyond_the_bound(tmp_path, capsys):
    from bittle.cli import MAX_DURATION_S, main

    status = main(["replay", "outputs/none.yaml", "--dry-run", str(tmp_path / "x.txt"), "--duration", "1e9"])
    assert status == 2 and f"at most {MAX_DURATION_S:g} s" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "status", "says"),
    [
        (["-m"], 2, "multirun (-m) is not supported: sweep a key with a grid axis"),
        (["--multirun", "gait=trot,pace"], 2, "multirun"),
        (["hydra.mode=MULTIRUN"], 2, "multirun"),
        (["++hydra.mode=MULTIRUN"], 2, "multirun"),
        (["--mu", "gait=trot,pace"], 2, "multirun"),
        (["seeds=1.5"], 2, "seeds must be an integer, got '1.5'"),
        (["progress=maybe"], 2, "progress must be true or false"),
    ],
)
def test_bad_command_lines_are_one_line_and_exit_2_writing_nothing(tmp_path, args, status, says):
    proc = run_cli("sweep", *args, cwd=tmp_path)
    assert proc.returncode == status and says in one_line(proc.stderr)
    assert not list(tmp_path.iterdir()), "nothing written (no multirun/ or outputs/)"


def test_help_is_ours_with_groups_grids_and_examples(tmp_path):
    proc = run_cli("sweep", "--help", cwd=tmp_path)
    assert proc.returncode == 0
    for part in ("config groups", "gait        trot", "grids", "omega       cpg.omega_stance (6 values)", "examples:"):
        assert part in proc.stdout, part
    assert "Powered by Hydra" not in proc.stdout


@pytest.mark.slow
def test_a_heatmap_of_a_text_column_is_a_one_line_error(run_copy):
    proc = run_cli("analysis.heatmap", str(run_copy), "--metric", "status")
    assert proc.returncode == 2
    assert "--metric must be a numeric column of the results" in one_line(proc.stderr)
