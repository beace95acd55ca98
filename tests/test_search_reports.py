"""What a study's summary and its report say (sweep/run/search/report.py, analysis/optimize_report.py): no best
from failures, trial numbers from 0 on the figure and the CSV, the points drawn on the keys searched."""

from __future__ import annotations

from pathlib import Path

from sweep.run.search import FAILED_SPEED_BLS, Param, Settings, format_search
from sweep.run.search.report import Progress, study_summary
from sweep.run.search.study import open_study

X = Param("cpg.omega_swing", "float", 2.0, 4.5)


def told(tmp_path: Path, results: list[tuple[float, str]], objective: str = "speed") -> dict:
    """The summary's ``search`` of a study (no trial run) told ``results``: (value, result) per point."""
    settings = Settings("random", [X], len(results), 0, 1, objective, 2.0, 1)
    study = open_study(settings, tmp_path, lambda m: None)
    for value, result in results:
        number, _ = study.ask({X.key: X.distribution()})
        study.tell(number, value, {"result": result})
    study.flush()
    return study_summary(study, settings, Progress(told=len(results)), 1.0, tmp_path)


# ----------------------------------------------------------------------------------------------- the summary
def test_a_study_whose_points_all_failed_has_no_best_and_says_why(tmp_path):
    s = told(tmp_path, [(FAILED_SPEED_BLS, "1 fell"), (FAILED_SPEED_BLS, "1 fell"), (FAILED_SPEED_BLS, "1 error")])
    assert s["best"] is None and s["failed"] == {"1 fell": 2, "1 error": 1}
    text = format_search(s)
    assert "best trial" not in text and "-1 BL/s" not in text
    assert "no stable point: all 3 finished trials failed (2 trials: 1 fell; 1 trial: 1 error)" in text


def test_the_best_is_the_best_stable_point_never_a_failure_marker(tmp_path):
    # a stable gait that walks backwards (-1.5 BL/s) is below the -1 that marks a failure: it is still the best
    s = told(tmp_path, [(FAILED_SPEED_BLS, "1 fell"), (-1.5, "stable"), (FAILED_SPEED_BLS, "outside the limits")])
    assert s["best"] == {"number": 1, "value": -1.5, "result": "stable"}
    assert "best trial #1: -1.5 BL/s, stable" in format_search(s)
