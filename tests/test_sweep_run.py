"""Sweeps end to end through the command line: the dataset, resume after SIGKILL, failing and dying trials, Dask."""

import time

import pandas as pd
import pyarrow.parquet as pq
import pytest
from support import TINY, local_cluster, sigkill_sweep_after, sweep

from sweep.run.session import update_latest
from sweep.run.store import load_results
from sweep.trial.metrics import METRIC_COLUMNS

pytestmark = pytest.mark.slow  # each test runs sweeps through the command line

VOLATILE = {"wall_s", "started_at", "host", "git_commit", "project_version"}


def comparable(df: pd.DataFrame) -> pd.DataFrame:
    """The rows without volatile columns, sorted; every trial must have run (two equal error rows prove nothing)."""
    assert df["status"].isin(["ok", "fell"]).all(), df.loc[~df["status"].isin(["ok", "fell"]), "error"].tolist()
    cols = [c for c in df.columns if c not in VOLATILE]
    return df[cols].sort_values("trial_key").reset_index(drop=True)


def test_a_tiny_sweep_writes_one_row_per_trial_with_the_fixed_schema(tmp_path):
    run = tmp_path / "run"
    proc = sweep(run, *TINY)
    df = pd.read_parquet(run / "results")
    assert len(df) == 4 and df["trial_key"].is_unique
    for col in (
        "trial_key",
        "gait",
        "robot",
        "seed",
        "cpg.omega_stance",
        "cpg.omega_swing",
        "mapping.hip_range",
        "robot.motor.force_nm",
        "sim.dt",
        "status",
        "error",
        "project_version",
        "git_commit",
        "engine_version",
        "harness_version",
        "controller",
        "started_at",
        *METRIC_COLUMNS,
    ):
        assert col in df.columns, col
    assert set(df["cpg.omega_stance"]) == {3.5, 4.5}
    assert (df["gait"] == "trot").all() and (df["robot"] == "laikago").all()
    assert set(df["status"]) <= {"ok", "fell"}
    schema = pq.read_schema(run / "results" / "results.parquet")
    assert str(schema.field("cpg.omega_stance").type) == "double"
    assert str(schema.field("seed").type) == "int64"
    assert (run / "config.yaml").is_file()
    assert "trials     4 in 2 cells" in proc.stdout and "throughput" in proc.stdout
    # a rerun into the same directory has nothing left to do
    again = sweep(run, *TINY)
    assert "0 run now, 4 already done" in again.stdout
    assert len(load_results(run)) == 4


def test_results_do_not_depend_on_n_jobs(tmp_path):
    sweep(tmp_path / "a", *TINY, "n_jobs=1")
    sweep(tmp_path / "b", *TINY, "n_jobs=2")
    pd.testing.assert_frame_equal(comparable(load_results(tmp_path / "a")), comparable(load_results(tmp_path / "b")))


def test_a_sweep_killed_with_sigkill_resumes_to_the_same_result(tmp_path):
    args = [
        "grid.axes.cpg.omega_stance=[3.0,3.5,4.0,4.5]",
        "grid.axes.cpg.omega_swing=[2.0,2.5]",
        "seeds=1",
        "trial.duration_s=4",
        "n_jobs=1",
        "progress=false",
    ]
    killed = tmp_path / "killed"
    sigkill_sweep_after(killed, args, 2, 120)
    partial = load_results(killed)
    assert 2 <= len(partial) < 8, "the kill must land mid-run"
    resumed = sweep(tmp_path / "ignored", *args, f"resume={killed}")
    assert f"{8 - len(partial)} run now, {len(partial)} already done" in resumed.stdout
    sweep(tmp_path / "whole", *args)
    pd.testing.assert_frame_equal(comparable(load_results(killed)), comparable(load_results(tmp_path / "whole")))


def test_a_trial_that_raises_becomes_an_error_row_and_the_sweep_goes_on(tmp_path):
    run = tmp_path / "run"
    proc = sweep(run, *TINY, "+grid.axes.trial.fault=[none,raise]")
    df = load_results(run)
    assert len(df) == 8
    bad = df[df["trial.fault"] == "raise"]
    assert (bad["status"] == "error").all() and bad["error"].str.contains("fault injected").all()
    assert (df[df["trial.fault"] == "none"]["status"] != "error").all()
    assert "errors 4" in proc.stdout


def test_a_trial_that_kills_its_worker_becomes_an_error_row_on_loky(tmp_path):
    run = tmp_path / "run"
    proc = sweep(run, *TINY, "+grid.axes.trial.fault=[none,exit]", "n_jobs=2", timeout=600)
    df = load_results(run)
    assert len(df) == 8
    dead = df[df["trial.fault"] == "exit"]
    assert (dead["status"] == "error").all() and dead["error"].str.contains("worker lost").all()
    assert (df[df["trial.fault"] == "none"]["status"] != "error").all()
    assert "workers lost" in proc.stdout


def test_update_latest_points_at_the_newest_run(tmp_path):
    outputs = tmp_path / "outputs"
    first, second = outputs / "2026-01-01" / "10-00-00.000001", outputs / "2026-01-01" / "10-00-00.000002"
    for d in (first, second):
        d.mkdir(parents=True)
        update_latest(d)
    assert (outputs / "latest").resolve() == second.resolve()


# --------------------------------------------------------------------------------------------------- Dask
@pytest.fixture(scope="module")
def dask_address():
    pytest.importorskip("distributed")
    with local_cluster(2) as cluster:
        yield cluster.scheduler_address


def test_dask_cluster_gives_the_same_results_as_loky(tmp_path, dask_address):
    assert dask_address.startswith("tcp://127.0.0.1:")
    sweep(tmp_path / "loky", *TINY)
    sweep(tmp_path / "dask", *TINY, "backend=dask", f"dask.address={dask_address}")
    pd.testing.assert_frame_equal(
        comparable(load_results(tmp_path / "loky")), comparable(load_results(tmp_path / "dask"))
    )


def test_a_trial_that_kills_its_dask_worker_becomes_an_error_row_without_hanging(tmp_path, dask_address):
    run, timeout_s = tmp_path / "run", 60  # trial_timeout_s: also how long the sweep waits for restarted workers
    t0 = time.monotonic()
    sweep(
        run,
        *TINY,
        "+grid.axes.trial.fault=[none,exit]",
        "backend=dask",
        f"dask.address={dask_address}",
        f"trial_timeout_s={timeout_s}",
        timeout=900,
    )
    took = time.monotonic() - t0
    df = load_results(run)
    assert len(df) == 8
    killers = df[df["trial.fault"] == "exit"]
    assert (killers["status"] == "error").all() and (killers["error_kind"] == "infrastructure").all()
    # each seen to kill its worker, not ended by the trial timeout ("timeout: ...") nor left unrun ("not run: ...")
    assert killers["error"].str.startswith("worker lost: ").all(), killers["error"].tolist()
    assert (df[df["trial.fault"] == "none"]["status"] != "error").all()  # none blamed for sharing a worker
    # without hanging: a sweep that waited out trial_timeout_s for each killer would take 4 x 60 s at least (its
    # trials take seconds)
    assert took < len(killers) * timeout_s, f"{took:.0f} s"


def test_resuming_a_run_with_other_fixed_values_is_refused(tmp_path):
    run = tmp_path / "run"
    sweep(run, *TINY)
    proc = sweep(run, *TINY, "mapping.knee_range=0.7", expect=2)
    assert "holds a run of another config (mapping.knee_range: 1.0 there, 0.7 now)" in proc.stderr
    assert len(load_results(run)) == 4
    grown = sweep(run, *TINY[1:], "grid.axes.cpg.omega_stance=[3.5,4.5,4.0]")  # a grid may grow
    assert "2 run now, 4 already done" in grown.stdout


def test_n_jobs_1_survives_a_trial_that_kills_its_process(tmp_path):
    run = tmp_path / "run"
    proc = sweep(run, *TINY, "+grid.axes.trial.fault=[none,exit]", "n_jobs=1")
    df = load_results(run)
    assert len(df) == 8
    assert (df[df["trial.fault"] == "exit"]["status"] == "error").all()
    assert (df[df["trial.fault"] == "none"]["status"] != "error").all()
    assert "workers lost 4" in proc.stdout
    assert "partial    4 of 8 planned trials are in: 4 have no result" in proc.stdout  # not read as complete


def test_a_refused_run_never_deletes_a_folder_it_did_not_make(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    sweep(mine, "grid=none", "mapping.hip_range=-1", expect=2)
    assert (mine / "notes.txt").read_text() == "keep me"
    fresh = tmp_path / "fresh"
    sweep(fresh, "grid=none", "trial.duration_s=-1", expect=2)
    assert not fresh.exists()  # a folder made by the refused run itself is removed
