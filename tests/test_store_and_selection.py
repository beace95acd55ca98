"""The result row is declared once and the store refuses what does not fit; one definition of the best cell."""

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from support import ANY_MOTORS, store_row, sweep

from sweep.config.errors import StoreError
from sweep.config.identity import HARNESS_VERSION
from sweep.run.store import ResultStore, run_schema
from sweep.trial.row import KEY_COLUMNS, OUTCOME_COLUMNS, PROVENANCE_COLUMNS, empty_row

SHORT = ("trial.settle_s=0.1", "trial.duration_s=0.2")


@pytest.mark.parametrize(
    ("overrides", "status"),
    [
        (SHORT, "ok"),
        ((*SHORT, "trial.spawn_rpy=[3.14159,0,0]"), "fell"),  # upside down: a roll fall at once
        ((*SHORT, "trial.fault=raise"), "error"),
    ],
)
def test_a_trial_row_has_exactly_the_declared_outcome_columns_with_their_types(trial, overrides, status):
    got = trial(*overrides)
    assert got["status"] == status, got["error"]
    assert list(got) == list(OUTCOME_COLUMNS)  # no column more, none less, in the declared order
    wrong = {
        k: f"{type(v).__name__}, declared {OUTCOME_COLUMNS[k].__name__}"
        for k, v in got.items()
        if not isinstance(v, OUTCOME_COLUMNS[k]) or (isinstance(v, bool) and OUTCOME_COLUMNS[k] is not bool)
    }
    assert wrong == {}
    assert empty_row().keys() == OUTCOME_COLUMNS.keys()


def test_the_store_writes_exactly_the_declared_columns_with_their_arrow_types(tmp_path):
    schema = run_schema({"cpg.omega_stance": pa.float64()})
    assert schema.names == [*KEY_COLUMNS, "cpg.omega_stance", *OUTCOME_COLUMNS, *PROVENANCE_COLUMNS]
    arrow = {bool: pa.bool_(), int: pa.int64(), float: pa.float64(), str: pa.string()}
    declared = {**KEY_COLUMNS, **OUTCOME_COLUMNS, **PROVENANCE_COLUMNS}
    stored = pq.read_schema(ResultStore(tmp_path, schema).append([{**store_row("a"), "cpg.omega_stance": 3.5}]))
    assert {n: stored.field(n).type for n in declared} == {n: arrow[t] for n, t in declared.items()}
    assert stored.field("cpg.omega_stance").type == pa.float64()


def test_a_column_the_schema_does_not_declare_is_refused_naming_it(tmp_path):
    store = ResultStore(tmp_path, run_schema({}))
    with pytest.raises(StoreError, match=r"result column 'stride_rms' is not in the run's schema"):
        store.append([{**store_row("a"), "stride_rms": 1.0}])
    store.append([store_row("b")])
    assert store.done_keys() == {"b"}


def test_a_run_of_another_shape_is_a_one_line_error_naming_the_columns(tmp_path):
    ResultStore(tmp_path, run_schema({"cpg.omega_stance": pa.float64()})).append([store_row("a")])
    with pytest.raises(
        StoreError, match=r"columns only now: \['mapping.hip_range'\]; only there: \['cpg.omega_stance'\]"
    ):
        ResultStore(tmp_path, run_schema({"mapping.hip_range": pa.float64()}))


ARGS = [
    *ANY_MOTORS,
    "grid.axes.cpg.omega_stance=[3.0,3.5]",
    "grid.axes.cpg.omega_swing=[3.0,4.5]",
    "seeds=1",
    "trial.settle_s=0.2",
    "trial.duration_s=2",
    "progress=false",
]


def best_line(stdout: str) -> str:
    return next(line for line in stdout.splitlines() if line.startswith("best "))


@pytest.mark.slow
def test_make_sweep_and_make_best_name_the_same_cell_under_the_stability_limits(tmp_path, capsys):
    import pandas as pd

    from analysis import best

    run = tmp_path / "run"
    proc = sweep(run, *ARGS)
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
    again = sweep(run, *ARGS, f"stability.yaw_max_rad={0.99 * yaw}")
    assert "0 run now" in again.stdout
    second = both_agree(again.stdout)
    values = ", ".join(f"{k}={df[df['cell_key'] == fastest][k].iloc[0]:g}" for k in axes)
    assert first is not None and second != values


@pytest.mark.slow
def test_a_run_of_another_harness_version_is_not_resumed(tmp_path):
    run, one_cell = tmp_path / "run", (*ARGS, "grid.axes.cpg.omega_swing=[3.0]", "grid.axes.cpg.omega_stance=[3.0]")
    sweep(run, *one_cell)
    path = run / "results" / "results.parquet"
    table = pq.read_table(path)
    assert set(table.column("harness_version").to_pylist()) == {HARNESS_VERSION}
    older = HARNESS_VERSION - 1  # deliberately another version: rows a previous harness wrote
    i = table.schema.get_field_index("harness_version")
    pq.write_table(table.set_column(i, "harness_version", pa.array([older] * len(table), pa.int64())), path)
    proc = sweep(run, *one_cell, expect=2)
    assert f"holds results of harness version {older}, this is version {HARNESS_VERSION}" in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in proc.stderr


def test_a_long_run_merges_its_parts_into_chunks_and_loses_or_doubles_no_row(tmp_path, monkeypatch):
    """One part a trial would leave 10^5 files in results/; every PARTS_PER_CHUNK parts become a chunk."""
    import sweep.run.store as store_module
    from sweep.run.session import open_store
    from sweep.run.store import load_results, run_lock

    monkeypatch.setattr(store_module, "PARTS_PER_CHUNK", 3)
    store = ResultStore(tmp_path, run_schema({}))
    for i in range(7):
        store.append([store_row(f"k{i}")])
    names = sorted(p.name.split("-", 1)[0] for p in (tmp_path / "results").glob("*.parquet"))
    assert names == ["chunk", "chunk", "part"]
    assert sorted(load_results(tmp_path)["trial_key"]) == [f"k{i}" for i in range(7)]
    again = ResultStore(tmp_path, run_schema({}))  # a resume reads the chunks and the part it finds
    assert again.done_keys() == {f"k{i}" for i in range(7)}
    again.append([store_row("k7")])
    assert again.done_keys() == {f"k{i}" for i in range(8)}
    with run_lock(tmp_path):  # the session's store knows its keys from the one scan at open, and its own appends
        opened, _ = open_store(tmp_path, {}, lambda m: None)
        (tmp_path / "results" / "stray.parquet").write_bytes(b"")  # not read again after the scan
        assert opened.done_keys() == {f"k{i}" for i in range(8)}
        opened.append([store_row("k8")])
        assert opened.stored_keys() == {f"k{i}" for i in range(9)}
        (tmp_path / "results" / "stray.parquet").unlink()
    compacted = again.compact()
    assert [p.name for p in (tmp_path / "results").glob("*.parquet")] == [compacted.name]
    assert sorted(load_results(tmp_path)["trial_key"]) == [f"k{i}" for i in range(9)]


def test_a_cells_mean_drift_and_yaw_are_the_per_cell_means_of_their_magnitudes_bit_for_bit():
    """selection.abs_means replaces a pandas call per cell (seconds at 10^4 cells): each cell's value must be
    that of the definition, NaN skipped, for cells of one seed or many, in any row order."""
    import numpy as np
    import pandas as pd

    from sweep.run.selection import abs_means

    rng = np.random.default_rng(3)
    sizes = [1, 2, 3, 7, 10, 17, 100]
    by = pd.Series(np.repeat([f"c{i:03d}" for i in range(len(sizes) * 20)], sizes * 20), name="cell_key")
    values = pd.Series(rng.normal(0, 0.3, len(by)) * 10.0 ** rng.integers(-3, 3, len(by)))
    values[rng.random(len(by)) < 0.2] = np.nan
    values[by == "c005"] = np.nan  # a cell whose values are all missing
    order = rng.permutation(len(by))
    by, values = by.iloc[order].reset_index(drop=True), values.iloc[order].reset_index(drop=True)
    expected = values.groupby(by, sort=True).agg(lambda s: s.abs().mean())
    found = abs_means(values, by)
    assert list(found.index) == list(expected.index)
    assert np.array_equal(found.to_numpy(), expected.to_numpy(), equal_nan=True)
    assert np.isnan(found["c005"]) and abs_means(values[:0], by[:0]).empty
