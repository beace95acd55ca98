"""The scale benchmark (bench.scale) measures what it says: every planned trial stored, found done by a resume's
planning, compacted into one file, analysed. Its timings are make bench's; here only its counts, at a tiny size."""

from __future__ import annotations

import pytest

from bench import scale


@pytest.mark.slow
def test_the_synthetic_run_is_stored_found_done_compacted_and_analysed(tmp_path):
    res = scale.measure(side=3, seeds=2, root=tmp_path)
    assert res["write"]["trials"] == 18
    assert res["plan"]["done"] == 18 and res["plan"]["todo"] == 0  # chunks and parts both read by the resume
    assert res["plan_compacted"]["done"] == 18 and res["plan_compacted"]["todo"] == 0
    before, after = res["disk_before_compaction"], res["disk_after_compaction"]
    assert before["files"] > after["files"] == 2  # results.parquet and config.yaml
    assert res["best"]["status"] == 0 and res["heatmap"]["status"] == 0
    table = scale.markdown(res)
    assert "resume planning (parts and chunks)" in table and "| files before compaction" in table
    assert not list(tmp_path.iterdir())  # the benchmark's run is removed after
