"""What a study's summary and its report say (sweep/run/search/report.py, analysis/optimize_report.py): no best
from failures, trial numbers from 0 on the figure and the CSV, the points drawn on the keys searched."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from analysis import optimize_report
from analysis.optimize_report import draw_progress, trials_table, write_report
from sweep import compose_config
from sweep.cli import run_sweep
from sweep.run.search import FAILED_SPEED_BLS, JOURNAL_NAME, Param, Settings, format_search, load_study
from sweep.run.search.report import Progress, study_summary
from sweep.run.search.study import SAMPLER_NAME, open_study
from sweep.run.store import load_results

SHORT = ["trial.settle_s=0.2", "trial.duration_s=0.3", "progress=false", "seeds=1", "n_jobs=1"]
OP_TRIAL_STATE_VALUES, OP_TRIAL_USER_ATTR = 6, 8
"""Optuna's journal op codes (optuna.storages.journal JournalOperation) of a trial's value and its attribute."""
X = Param("cpg.omega_swing", "float", 2.0, 4.5)


def search(run: Path, *overrides: str) -> dict:
    return run_sweep(compose_config(list(overrides)), run, overrides=list(overrides), say=lambda m: None)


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


def test_a_resumed_study_whose_sampler_state_is_missing_says_so_in_one_line(tmp_path):
    settings = Settings("tpe", [X], 4, 0, 1, "speed", 2.0, 1)
    study = open_study(settings, tmp_path, lambda m: None)
    study.ask({X.key: X.distribution()})
    study.flush()
    assert (tmp_path / SAMPLER_NAME).is_file()
    said: list[str] = []
    open_study(settings, tmp_path, said.append)
    assert said == []  # restored
    (tmp_path / SAMPLER_NAME).unlink()
    open_study(settings, tmp_path, said.append)
    assert len(said) == 1 and "\n" not in said[0]
    assert said[0].startswith(f"no {SAMPLER_NAME} beside the journal")
    assert "seeded from (search.seed, 1 trial)" in said[0]


# ----------------------------------------------------------------------------------------------- the report
@pytest.fixture(scope="module")
def all_failed(tmp_path_factory) -> Path:
    """A study of 3 points whose every trial raises (trial.fault=raise)."""
    run = tmp_path_factory.mktemp("failed") / "run"
    search(run, "search=random", "search.budget=3", "trial.fault=raise", *SHORT)
    return run


@pytest.fixture(scope="module")
def no_omega(tmp_path_factory) -> Path:
    """A study of 4 points over mapping.hip_range and cpg.gamma only (neither omega searched)."""
    run = tmp_path_factory.mktemp("gamma") / "run"
    space = ["~search.space.cpg.omega_stance", "~search.space.cpg.omega_swing", "~search.space.mapping.knee_range"]
    search(run, "search=random", "search.budget=4", *space, "+search.space.cpg.gamma={low:1,high:10}", *SHORT)
    return run


def _labels(ax) -> list[str]:
    return [line.get_label() for line in ax.get_lines()]


@pytest.mark.slow
def test_a_study_whose_points_all_failed_draws_no_best_so_far_and_says_so(all_failed, monkeypatch):
    summary = search(all_failed, "search=random", "search.budget=3", "trial.fault=raise", *SHORT)
    assert summary["search"]["best"] is None and "no stable point" in format_search(summary["search"])
    df = trials_table(load_study(all_failed))
    assert df["best_so_far"].isna().all()
    fig = draw_progress(df, "speed", None, "t")
    ax = fig.axes[0]
    assert "best so far" not in _labels(ax) and "stable" not in _labels(ax)
    assert any(t.get_text().startswith("no stable point: all 3 trials failed") for t in ax.texts)
    drawn = [y for line in ax.get_lines() for y in line.get_ydata()]
    assert FAILED_SPEED_BLS not in drawn  # the value that marks a failure is not drawn as a speed
    ranked = []
    draw = optimize_report.draw_importance
    monkeypatch.setattr(optimize_report, "draw_importance", lambda *a: ranked.append(draw(*a)[1]) or draw(*a))
    write_report(all_failed)
    assert ranked == [{}]  # no importances ranked from the failure markers' values
    assert pd.read_csv(all_failed / "search_trials.csv")["best_so_far"].isna().all()


@pytest.mark.slow
def test_the_progress_figure_and_the_csv_number_trials_alike_from_0(no_omega):
    write_report(no_omega)
    csv = pd.read_csv(no_omega / "search_trials.csv")
    assert list(csv["number"]) == [0, 1, 2, 3]
    fig = draw_progress(trials_table(load_study(no_omega)), "speed", None, "t")
    ax = fig.axes[0]
    xs = sorted(x for line in ax.get_lines() for x in line.get_xdata() if not math.isnan(x))
    points = [x for line in ax.get_lines() if line.get_label() != "best so far" for x in line.get_xdata()]
    assert sorted(points) == list(csv["number"])  # every trial drawn once, at its CSV number
    assert set(xs) <= set(csv["number"])
    assert "from 0" in ax.get_xlabel()


@pytest.mark.slow
def test_the_points_are_drawn_on_the_searched_keys_when_neither_omega_is_searched(no_omega, monkeypatch):
    figures = []
    draw = optimize_report.draw_points
    monkeypatch.setattr(optimize_report, "draw_points", lambda *a, **k: figures.append(draw(*a, **k)) or figures[-1])
    written = write_report(no_omega)
    assert no_omega / "search_points.png" in written
    ax = figures[0].axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("hip_range", "gamma")
    df = pd.read_csv(no_omega / "search_trials.csv")
    stable = df["result"] == "stable"
    drawn = sum(len(c.get_offsets()) for c in ax.collections) - int(stable.any())  # less the best's star
    assert drawn == len(df)


@pytest.mark.slow
def test_a_study_of_one_key_leaves_the_points_figure_out_saying_why(tmp_path):
    run = tmp_path / "run"
    one = ["~search.space.mapping", "~search.space.cpg.omega_swing"]
    search(run, "search=random", "search.budget=2", *one, *SHORT)
    said: list[str] = []
    written = write_report(run, say=said.append)
    assert not (run / "search_points.png").exists() and run / "search_points.png" not in written
    assert said == [
        "search_points.png left out: the study searches one key (cpg.omega_stance), not a plane; "
        "search_progress.png and search_trials.csv show its points"
    ]


@pytest.mark.slow
def test_points_in_flight_whose_seeds_were_all_stored_are_completed_not_called_repeats(tmp_path):
    run = tmp_path / "run"
    args = ["search=random", "search.budget=2", "search.batch=2", *SHORT]
    search(run, *args)
    # a stop after both points' rows were stored, before their values reached the journal: drop the tell lines
    journal = run / JOURNAL_NAME
    told = {OP_TRIAL_STATE_VALUES, OP_TRIAL_USER_ATTR}
    kept = [line for line in journal.read_text().splitlines(True) if json.loads(line)["op_code"] not in told]
    journal.write_text("".join(kept))
    assert [t.state.name for t in load_study(run).get_trials()] == ["RUNNING", "RUNNING"]
    s = search(run, *args)["search"]
    assert (s["resumed"], s["reused"], s["told_now"], s["finished"]) == (2, 0, 2, 2)
    text = format_search(s)
    assert "2 completed from before the stop" in text and "repeated" not in text
    assert len(load_results(run)) == 2  # none run again
