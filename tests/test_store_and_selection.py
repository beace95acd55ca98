"""The result row is declared once and the store refuses what does not fit; one definition of the best cell."""

import subprocess
import sys

import pyarrow as pa
import pytest

from sweep.config.errors import StoreError
from sweep.run.store import ResultStore, run_schema
from sweep.trial.episode import ROW_COLUMNS
from sweep.trial.row import KEY_COLUMNS, OUTCOME_COLUMNS, PROVENANCE_COLUMNS, empty_row


def row(key: str) -> dict:
    return {**empty_row(), "trial_key": key, "cell_key": "c", "seed": 1, "seed_index": 0, "harness_version": 2}


def test_the_trial_row_is_the_declared_outcome_columns_and_the_store_writes_exactly_the_declared_ones():
    assert tuple(OUTCOME_COLUMNS) == ROW_COLUMNS
    schema = run_schema({"cpg.omega_stance": pa.float64()})
    assert schema.names == [*KEY_COLUMNS, "cpg.omega_stance", *OUTCOME_COLUMNS, *PROVENANCE_COLUMNS]


def test_a_column_the_schema_does_not_declare_is_refused_naming_it(tmp_path):
    store = ResultStore(tmp_path, run_schema({}))
    with pytest.raises(StoreError, match=r"result column 'stride_rms' is not in the run's schema"):
        store.append([{**row("a"), "stride_rms": 1.0}])
    store.append([row("b")])
    assert store.done_keys() == {"b"}


def test_a_run_of_another_shape_is_a_one_line_error_naming_the_columns(tmp_path):
    ResultStore(tmp_path, run_schema({"cpg.omega_stance": pa.float64()})).append([row("a")])
    with pytest.raises(
        StoreError, match=r"columns only now: \['mapping.hip_range'\]; only there: \['cpg.omega_stance'\]"
    ):
        ResultStore(tmp_path, run_schema({"mapping.hip_range": pa.float64()}))


ARGS = [
    "grid.axes.cpg.omega_stance=[3.0,3.5]",
    "grid.axes.cpg.omega_swing=[3.0,4.5]",
    "seeds=1",
    "trial.settle_s=0.2",
    "trial.duration_s=2",
    "progress=false",
]


def sweep(run, *extra):
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", *ARGS, *extra, f"hydra.run.dir={run}"], capture_output=True, text=True
    )
    return proc


def best_line(stdout: str) -> str:
    return next(line for line in stdout.splitlines() if line.startswith("best "))


@pytest.mark.slow
def test_make_sweep_and_make_best_name_the_same_cell_under_the_stability_limits(tmp_path, capsys):
    import pandas as pd

    from analysis import best

    run = tmp_path / "run"
    proc = sweep(run)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_parquet(run / "results")
    ok = df[df["status"] == "ok"]
    assert len(ok) >= 2
    axes = ["cpg.omega_stance", "cpg.omega_swing"]

    def both_agree(stdout: str) -> str | None:
        capsys.readouterr()
        code = best.main([str(run)])
        chosen = capsys.readouterr().out
        if code != 0:  # no stable cell: the sweep's summary says so too
            assert "best       none: no stable cell" in stdout
            return None
        where = next(line for line in chosen.splitlines() if line.startswith("best cell")).split("  ", 1)[1]
        where = where.split(" (")[0]
        assert where in best_line(stdout), (best_line(stdout), where)
        return where

    first = both_agree(proc.stdout)
    # a yaw limit just below the fastest cell's: the summary must exclude it too (the old one did not)
    fastest = ok.groupby("cell_key")["speed_bls"].mean().idxmax()
    yaw = float(df[df["cell_key"] == fastest]["yaw_rad"].abs().mean())
    again = sweep(run, f"stability.yaw_max_rad={0.99 * yaw}")
    assert again.returncode == 0 and "0 run now" in again.stdout
    second = both_agree(again.stdout)
    values = ", ".join(f"{k}={df[df['cell_key'] == fastest][k].iloc[0]:g}" for k in axes)
    assert first is not None and second != values


@pytest.mark.slow
def test_a_run_of_another_harness_version_is_not_resumed(tmp_path):
    import pyarrow.parquet as pq

    run = tmp_path / "run"
    assert sweep(run, "grid.axes.cpg.omega_swing=[3.0]", "grid.axes.cpg.omega_stance=[3.0]").returncode == 0
    path = run / "results" / "results.parquet"
    table = pq.read_table(path)
    i = table.schema.get_field_index("harness_version")
    pq.write_table(table.set_column(i, "harness_version", pa.array([1] * len(table), pa.int64())), path)
    proc = sweep(run, "grid.axes.cpg.omega_swing=[3.0]", "grid.axes.cpg.omega_stance=[3.0]")
    assert proc.returncode == 2
    assert "holds results of harness version 1, this is version" in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in proc.stderr
