"""Search beyond the grid (sweep/run/search/): rows of a study, resume after SIGKILL, seeded proposals, bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
from omegaconf import OmegaConf
from support import ANY_MOTORS, sigkill_sweep_after, sweep

from analysis.best import write_best
from analysis.optimize_report import main as optimize_main
from analysis.optimize_report import write_report
from analysis.report import main as report_main
from analysis.run import load_run
from sweep import compose_config
from sweep.cli import run_sweep
from sweep.config.errors import ConfigError
from sweep.config.schema import StabilityConfig
from sweep.overrides import check_overrides
from sweep.run.search import FAILED_SPEED_BLS, JOURNAL_NAME, Settings, format_search, load_study, objective
from sweep.run.store import load_results

SHORT = ["trial.settle_s=0.2", "trial.duration_s=0.5", "progress=false", "seeds=1"]
LIMITS = StabilityConfig(lateral_max_frac=0.5, yaw_max_rad=1.0, roll_rms_max_rad=0.15, pitch_rms_max_rad=0.15)


def search(run: Path, *overrides: str) -> dict:
    return run_sweep(compose_config(list(overrides)), run, overrides=list(overrides), say=lambda m: None)


def proposals(run: Path) -> list[tuple]:
    """The study's points in trial order, as (number, params...)."""
    trials = load_study(run).get_trials(deepcopy=False)
    return [(t.number, *sorted(t.params.items())) for t in sorted(trials, key=lambda t: t.number)]


# ----------------------------------------------------------------------------------------------- objective
def _row(status="ok", speed=2.0, lateral=0.1, distance=10.0):
    return {
        "trial_key": f"k{speed}{status}",
        "status": status,
        "speed_bls": speed,
        "speed_mps": speed * 0.58,
        "distance_m": distance,
        "lateral_m": lateral,
        "yaw_rad": 0.1,
        "roll_rms_rad": 0.05,
        "pitch_rms_rad": 0.05,
        "cost_of_transport": 0.7,
    }


SETTINGS = Settings("tpe", [], 6, 0, 1, "speed", 2.0, 2)


def test_the_objective_is_the_mean_speed_of_a_stable_point_and_a_fall_is_a_failure():
    assert objective([_row(speed=2.0), _row(speed=3.0)], SETTINGS, LIMITS).value == pytest.approx(2.5)
    fell = objective([_row(speed=2.0), _row(status="fell", speed=4.0)], SETTINGS, LIMITS)
    assert fell.value == FAILED_SPEED_BLS and fell.result == "1 fell" and fell.seeds_up == 1
    drifting = objective([_row(lateral=8.0), _row(lateral=8.0)], SETTINGS, LIMITS)
    assert drifting.value == FAILED_SPEED_BLS and drifting.result == "outside the stability limits"
    cot = Settings("tpe", [], 6, 0, 1, "cot", 2.5, 2)
    assert objective([_row(speed=3.0), _row(speed=3.0)], cot, LIMITS).value == pytest.approx(0.7)
    assert objective([_row(speed=2.0), _row(speed=2.0)], cot, LIMITS).result.startswith("slower than")


# ----------------------------------------------------------------------------------------------- bad input
BAD = [
    (
        ["search=tpe", "+search.space.cpg.omega_stancee={low:1,high:2}"],
        "search.space.cpg.omega_stancee is not a config key (did you mean cpg.omega_stance",
    ),
    (["search=tpe", "search.space.cpg.omega_stance.low=4.5"], "search.space.cpg.omega_stance.low must be < high"),
    (
        ["search=tpe", "search.space.cpg.omega_swing.log=true", "search.space.cpg.omega_swing.low=0"],
        "search.space.cpg.omega_swing.low must be > 0 on a log scale",
    ),
    (["search=random", "search.budget=0"], "search.budget must be an integer >= 1, got 0"),
    (
        ["search=cmaes", "+search.space.gait.name=[trot,pace]"],
        "search.space.gait.name is a list of choices, which CMA-ES cannot sample: use search=tpe",
    ),
    (
        ["search=tpe", "search.space.cpg.omega_stance.low=-1"],
        "search.space.cpg.omega_stance.low = -1.0: cpg.omega_stance must be > 0",
    ),
    (["search=tpe", "cpg.omega_swing=3"], "cpg.omega_swing=3 would be replaced by the search over cpg.omega_swing"),
    (["search=tpe", "grid=gains"], "grid=gains: a search samples search.space instead of a grid's cells"),
    (["search=tpe", "search.batch=0"], "search.batch must be an integer >= 1"),
    (["search=tpe", "+search.space.mapping.hip_base=[0.1, 0.2, 0.1]"], "search.space.mapping.hip_base must list each"),
]


@pytest.mark.parametrize(("overrides", "message"), BAD)
def test_bad_input_is_one_line_naming_the_key_before_any_trial(tmp_path, overrides, message):
    run = tmp_path / "run"
    with pytest.raises(ConfigError) as err:
        search(run, *overrides, *SHORT)
    text = str(err.value)
    assert text.startswith(message.split(" ")[0]) and message in text and "\n" not in text
    assert not (run / "results").exists() and not (run / JOURNAL_NAME).exists()


class Said(Exception):
    """Raised by a ``say`` that stops the run at its first line."""


def test_a_tpe_study_longer_than_tpe_stays_cheap_is_told_so_before_its_first_trial(tmp_path):
    from dataclasses import replace

    from sweep.run.search.study import TPE_CHEAP_POINTS, sampler_cost

    said: list[str] = []

    def say(message: str) -> None:
        said.append(message)
        raise Said

    run = tmp_path / "run"
    overrides = ["search=tpe", f"search.budget={TPE_CHEAP_POINTS + 1}", *SHORT]
    with pytest.raises(Said):
        run_sweep(compose_config(overrides), run, overrides=overrides, say=say)
    assert said[0].startswith(f"search.budget={TPE_CHEAP_POINTS + 1}: TPE") and "search=cmaes" in said[0]
    assert not (run / "results").exists() and not (run / JOURNAL_NAME).exists()  # said before anything ran
    assert sampler_cost(replace(SETTINGS, budget=TPE_CHEAP_POINTS)) is None
    assert sampler_cost(replace(SETTINGS, name="cmaes", budget=10 * TPE_CHEAP_POINTS)) is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["search=tpe", "search.space.cpg.omega_stancee.low=3"],
            "search.space.cpg.omega_stancee is not a config key (did you mean cpg.omega_stance",
        ),
        (
            ["search=tpe", "search.space.cpg.gamma.low=3"],
            "to add it, write +search.space.cpg.gamma={low: .., high: ..}",
        ),
        (["search=gp"], "search must be one of cmaes, none, random, tpe"),
    ],
)
def test_the_command_line_precheck_names_searched_keys_with_suggestions(argv, message):
    with pytest.raises(ConfigError, match=None) as err:
        check_overrides(argv)
    assert message in str(err.value)
    check_overrides(["search=tpe", "+search.space.cpg.gamma={low:1,high:10}", "search.space.cpg.omega_swing.high=5"])


# ----------------------------------------------------------------------------------------------- runs
@pytest.mark.slow
def test_a_tiny_search_writes_one_row_per_trial_with_search_trial_and_make_best_reruns_its_cell(tmp_path):
    run = tmp_path / "run"
    summary = search(run, "search=tpe", "search.budget=6", *SHORT, *ANY_MOTORS)
    assert summary["search"]["finished"] == 6 and summary["search"]["in_flight"] == 0
    df = load_results(run)
    assert len(df) == 6 and df["trial_key"].is_unique
    assert sorted(df["search_trial"].astype(int)) == list(range(6))
    for key in ("cpg.omega_stance", "cpg.omega_swing", "mapping.hip_range", "mapping.knee_range"):
        assert df[key].nunique() == 6  # every point's parameters are ordinary config columns
        assert df[key].between(*{"cpg": (2.0, 4.5)}.get(key.split(".")[0], (0.0, 2.0))).all()
    # make best picks a cell of the study and writes a best.yaml that reruns it: same cell, same speed
    path, choice = write_best(load_run(run), LIMITS)
    best = OmegaConf.load(path)
    assert best.search.name == "none" and best.grid.axes == {}
    rerun = run_sweep(best, tmp_path / "rerun", say=lambda m: None)
    again = load_results(tmp_path / "rerun")
    assert again["cell_key"].iloc[0] == choice.cell_key
    assert again["speed_bls"].iloc[0] == pytest.approx(choice.speed_bls, rel=1e-12)
    assert rerun["best"]["speed_bls"] == pytest.approx(choice.speed_bls, rel=1e-12)
    # the report draws from the journal
    written = write_report(run, reference=3.15)
    names = ["search_progress.png", "search_points.png", "search_importance.png", "search_trials.csv"]
    assert written == [run / name for name in names]
    for png in written[:3]:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000, png  # a drawn figure
    trials = pd.read_csv(written[3])
    assert len(trials) == 6 and sorted(trials["number"]) == list(range(6))
    # a grid into the study's directory, and a study with another space, are refused before any trial
    with pytest.raises(ConfigError, match="holds a search=tpe study"):
        search(run, *SHORT, "grid=none")
    with pytest.raises(ConfigError, match=r"search.space differs from the study in .*cpg.omega_swing"):
        search(run, "search=tpe", "search.budget=6", "search.space.cpg.omega_swing.high=4.0", *SHORT)
    with pytest.raises(ConfigError, match="search.seed differs from the study"):
        search(run, "search=tpe", "search.budget=6", "search.seed=1", *SHORT)
    assert len(load_results(run)) == 6


@pytest.mark.slow
@pytest.mark.parametrize("sampler", ["random", "tpe"])
def test_the_same_seed_proposes_the_same_points_on_one_worker(tmp_path, sampler):
    args = [f"search={sampler}", "search.budget=12", "n_jobs=1", *SHORT, "trial.duration_s=0.2"]
    search(tmp_path / "a", *args)
    search(tmp_path / "b", *args)
    search(tmp_path / "c", *args, "search.seed=1")
    a, b, c = (proposals(tmp_path / n) for n in "abc")
    assert len(a) == 12 and a == b
    assert a != c


@pytest.mark.slow
def test_a_batch_proposes_the_same_points_whatever_the_workers(tmp_path):
    args = ["search=tpe", "search.budget=14", "search.batch=2", *SHORT, "trial.duration_s=0.2"]
    search(tmp_path / "one", *args, "n_jobs=1")
    search(tmp_path / "two", *args, "n_jobs=2")
    assert proposals(tmp_path / "one") == proposals(tmp_path / "two")


@pytest.mark.slow
def test_a_search_killed_with_sigkill_resumes_to_exactly_the_budget_without_repeating_a_point(tmp_path):
    args = ["search=random", "search.budget=8", "seeds=2", "trial.duration_s=3", "n_jobs=1", "progress=false"]
    killed = tmp_path / "killed"
    sigkill_sweep_after(killed, args, 5, 180)  # an odd number of seeds back: a point in flight, one seed stored
    partial = load_results(killed)
    assert 5 <= len(partial) < 16, "the kill must land mid-search"
    before = proposals(killed)
    resumed = sweep(tmp_path / "ignored", *args, f"resume={killed}")
    assert "8 of 8 trials finished" in resumed.stdout
    study = load_study(killed)
    trials = study.get_trials(deepcopy=False)
    assert len(trials) == 8 and all(t.state.name == "COMPLETE" for t in trials)
    after = proposals(killed)
    assert after[: len(before)] == before  # the points asked before the kill are the ones completed
    points = [p[1:] for p in after]
    assert len(set(points)) == 8  # no point proposed twice
    df = load_results(killed)
    assert len(df) == 16 and df["trial_key"].is_unique  # no trial run twice, none lost
    assert df.groupby("search_trial").size().to_dict() == dict.fromkeys(range(8), 2)
    assert partial["trial_key"].isin(df["trial_key"]).all()
    kept = df.set_index("trial_key").loc[partial["trial_key"], "started_at"]
    assert (kept.to_numpy() == partial["started_at"].to_numpy()).all()  # the stored seeds were not rerun


@pytest.mark.slow
def test_a_resume_with_a_budget_below_the_trials_done_is_refused_naming_it_and_writes_nothing(tmp_path):
    run = tmp_path / "run"
    search(run, "search=random", "search.budget=3", *SHORT)
    files = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    with pytest.raises(ConfigError) as err:
        search(run, "search=random", "search.budget=2", *SHORT)
    text = str(err.value)
    assert text.startswith("search.budget=2 is below the 3 trials the study in") and "\n" not in text
    assert "search.budget>=3" in text
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == files  # nothing written
    again = search(run, "search=random", "search.budget=3", *SHORT)  # the budget reached: a report, nothing run
    assert again["search"]["finished"] == 3 and again["search"]["told_now"] == 0
    assert "3 of 3 trials finished (0 now" in format_search(again["search"])
    assert len(load_results(run)) == 3


@pytest.mark.slow
def test_a_journal_that_lost_records_or_was_damaged_inside_is_refused_naming_the_trials(tmp_path, capsys):
    """A journal cut to its first records then resumed with a larger budget numbered new points as the lost ones
    (two rows for one search_trial, both ranked); a line damaged inside ended resume and reports in a traceback."""
    args = ["search=random", "search.budget=4", *SHORT, "n_jobs=1"]
    run = tmp_path / "run"
    search(run, *args)
    whole = (run / JOURNAL_NAME).read_bytes()
    lost = tmp_path / "lost"
    shutil.copytree(run, lost)
    third = whole.index(b'"op_code":4', whole.index(b'"op_code":4', whole.index(b'"op_code":4') + 1) + 1)
    (lost / JOURNAL_NAME).write_bytes(whole[: third + 20])  # trials 2 and 3 lost, their rows stored
    with pytest.raises(ConfigError, match=r"has lost study trial\(s\) 2-3, whose rows the results hold"):
        search(lost, *args[:1], "search.budget=6", *args[2:])
    df = load_results(lost)
    assert len(df) == 4 and df.groupby("search_trial")["cell_key"].nunique().eq(1).all()  # nothing ran
    damaged = tmp_path / "damaged"
    shutil.copytree(run, damaged)
    lines = whole.split(b"\n")
    lines[6] = lines[6][:10]  # bytes lost inside the journal, the records after intact
    (damaged / JOURNAL_NAME).write_bytes(b"\n".join(lines))
    with pytest.raises(ConfigError, match=r"line 7 of \d+ is not a journal record"):
        search(damaged, *args)
    assert optimize_main([str(damaged)]) == 1  # its error status, one line
    err = capsys.readouterr().err
    assert "line 7 of" in err and "Traceback" not in err
    assert report_main([str(damaged)]) == 0
    assert "the study cannot be read" in (damaged / "report.html").read_text()


@pytest.mark.slow
def test_a_study_stopped_and_resumed_proposes_the_points_of_one_run_uninterrupted(tmp_path):
    # 12 trials in batches of 2: the 10 random points of TPE's start, then its model. Stopped by a budget that cuts
    # a batch: before the sampler was kept, the resume drew other points from trial 5; before the batches kept
    # their places, TPE's points (from trial 10) were asked with other points in flight.
    args = ["search=tpe", "search.batch=2", "n_jobs=1", *SHORT, "trial.duration_s=0.2"]
    search(tmp_path / "whole", *args, "search.budget=12")
    search(tmp_path / "stopped", *args, "search.budget=5")
    said = []
    cfg = compose_config([*args, "search.budget=12"])
    run_sweep(cfg, tmp_path / "stopped", overrides=[*args, "search.budget=12"], say=said.append)
    assert not [m for m in said if "sampler" in m]  # the sampler was restored, not reseeded
    assert proposals(tmp_path / "stopped") == proposals(tmp_path / "whole")
