"""After every kind of repair the dataset reads with the tools the docs name: pandas and pyarrow."""

from pathlib import Path

import pandas as pd
import pyarrow.dataset as ds
import pytest

from sweep.config.identity import HARNESS_VERSION
from sweep.run.store import DAMAGED_DIR, RESULTS_DIR, ResultStore, run_schema, scan_store
from sweep.trial.row import empty_row


def row(key: str) -> dict:
    return {
        **empty_row(),
        "trial_key": key,
        "cell_key": "c",
        "seed": 1,
        "seed_index": 0,
        "harness_version": HARNESS_VERSION,
    }


def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def readable_keys(run: Path) -> set[str]:
    """The trial keys as pandas and as pyarrow read the dataset folder (they must agree)."""
    by_pandas = set(pd.read_parquet(run / RESULTS_DIR)["trial_key"])
    by_arrow = set(ds.dataset(run / RESULTS_DIR, format="parquet").to_table().column("trial_key").to_pylist())
    assert by_pandas == by_arrow
    return by_pandas


@pytest.mark.parametrize("damaged", ["part", "compacted"])
def test_the_dataset_reads_with_pandas_and_pyarrow_after_a_damaged_file_is_set_aside(tmp_path, damaged):
    store = ResultStore(tmp_path, run_schema({}))
    first = store.append([row("a")])
    if damaged == "compacted":
        first = store.compact()  # results.parquet holds "a"
    store.append([row("b")])
    truncate(first)
    moved = scan_store(tmp_path).set_aside
    assert [(p, d.parent) for p, d, _ in moved] == [(first, tmp_path / DAMAGED_DIR)] and moved[0][1].is_file()
    assert readable_keys(tmp_path) == {"b"}  # the readers descend into results/: nothing unreadable is left there
    assert not (tmp_path / RESULTS_DIR / DAMAGED_DIR).exists()


@pytest.mark.slow
@pytest.mark.parametrize("tool", ["analysis.best", "analysis.heatmap"])
def test_an_analysis_that_cannot_write_says_which_file_in_one_line(tmp_path, tool, capsys):
    """A read-only run folder gave an OSError traceback. A directory where the file goes refuses the write even
    to root, as a read-only folder refuses it to a user."""
    import importlib
    import shutil

    from support import TINY, sweep

    run = tmp_path / "run"
    sweep(run, *TINY)
    for name in ("best.yaml", "heatmap_trot_distance_m.png", "heatmap_trot_distance_m.csv"):
        shutil.rmtree(run / name, ignore_errors=True)
        (run / name).unlink(missing_ok=True)
        (run / name).mkdir()
    capsys.readouterr()
    assert importlib.import_module(tool).main([str(run)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: cannot write ") and str(run) in err and len(err.strip().splitlines()) == 1, err


def overwrite_pages(path: Path, column: str) -> None:
    """Overwrite the pages of one column of a Parquet file with 0xff bytes, its footer kept whole."""
    import pyarrow.parquet as pq

    meta = pq.read_metadata(path)
    index = [meta.schema.column(i).name for i in range(meta.num_columns)].index(column)
    chunk = meta.row_group(0).column(index)
    start = chunk.dictionary_page_offset or chunk.data_page_offset
    data = bytearray(path.read_bytes())
    data[start : start + chunk.total_compressed_size] = b"\xff" * chunk.total_compressed_size
    path.write_bytes(bytes(data))


def test_a_file_whose_other_pages_are_damaged_is_named_by_readers_and_set_aside_by_the_compaction(tmp_path, capsys):
    """The resume's scan reads each file's footer and key columns only: a page of another column that no longer
    decodes is found when the file is read whole, by the readers and by the store's compaction."""
    from sweep.run.store import load_results

    store = ResultStore(tmp_path, run_schema({}))
    store.append([row("a")])
    bad = store.append([row("b")])
    overwrite_pages(bad, "speed_bls")
    assert list(load_results(tmp_path)["trial_key"]) == ["a"] and f"skipped {bad}" in capsys.readouterr().err
    said: list[str] = []
    resumed = ResultStore(tmp_path, run_schema({}), say=said.append)  # a later run's store: it reads the files
    resumed.compact()
    assert [(p, d.parent) for p, d, _ in resumed.set_aside] == [(bad, tmp_path / DAMAGED_DIR)]
    assert len(said) == 1 and str(bad) in said[0] and "a resume runs its trials again" in said[0]
    assert readable_keys(tmp_path) == {"a"} and ResultStore(tmp_path, run_schema({})).done_keys() == {"a"}


def test_a_file_set_aside_by_a_merge_is_no_longer_counted_as_done(tmp_path):
    """A store opened with a resume's scan (footers and key columns) learns, when its compaction sets a file aside,
    that the file's trials are not stored: a run that then ends says so (it ends unfinished, sweep.cli)."""

    first = ResultStore(tmp_path, run_schema({}))
    first.append([row("a")])
    overwrite_pages(first.append([row("b")]), "speed_bls")
    resumed = ResultStore(tmp_path, run_schema({}), scanned=scan_store(tmp_path).keys, say=lambda _s: None)
    assert resumed.done_keys() == {"a", "b"}  # the scan reads no page of speed_bls
    resumed.compact()
    assert len(resumed.set_aside) == 1 and resumed.done_keys() == {"a"}


def test_files_an_earlier_version_set_aside_inside_the_dataset_are_moved_out(tmp_path):
    """A run repaired before this change kept results/damaged/ inside the dataset, unreadable to pandas."""
    store = ResultStore(tmp_path, run_schema({}))
    store.append([row("a")])
    old = tmp_path / RESULTS_DIR / DAMAGED_DIR
    old.mkdir()
    (old / "part-broken.parquet").write_bytes(b"PAR1 not a parquet file")
    moved = scan_store(tmp_path).set_aside
    assert [d for _, d, _ in moved] == [tmp_path / DAMAGED_DIR / "part-broken.parquet"] and not old.exists()
    assert readable_keys(tmp_path) == {"a"}


def test_a_sweep_into_a_run_directory_it_cannot_write_says_so_in_one_line(tmp_path):
    """A read-only run folder gave Hydra's traceback. A file where Hydra's .hydra/ folder goes refuses the write
    even to root, as a read-only folder refuses it to a user."""
    import subprocess
    import sys

    run = tmp_path / "run"
    run.mkdir()
    (run / ".hydra").write_text("")
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", "grid=none", "seeds=1", f"resume={run}"], capture_output=True, text=True
    )
    assert proc.returncode in (1, 2) and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", "grid=none", "seeds=1", f"hydra.run.dir={run}"], capture_output=True, text=True
    )
    assert proc.returncode == 1 and proc.stderr.strip().splitlines()[-1].startswith("error: cannot write in the run")
    assert "Traceback" not in proc.stderr
