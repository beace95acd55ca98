"""Feasibility in every choice of "best" on the sweep's side: a cell outside the robot's envelope is never the
best of a run (make best, the summary) nor of a study, and a run with no feasible cell says which stable cell
is fastest anyway, labelled infeasible."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from sweep.config.schema import StabilityConfig
from sweep.run.search import FAILED_SPEED_BLS, Param, Settings, objective
from sweep.run.search.report import Progress, study_summary
from sweep.run.search.study import open_study
from sweep.run.selection import NoStableCell, select_best
from sweep.run.summary import format_summary, summarize

AXES = ["cpg.omega_stance", "cpg.omega_swing"]
LIMITS = StabilityConfig(lateral_max_frac=0.5, yaw_max_rad=1.0, roll_rms_max_rad=0.15, pitch_rms_max_rad=0.15)


def row(ws: float, seed: int, speed: float, share: float, status: str = "ok") -> dict:
    """A seed's row of cell (ws, 2.0): feasible when ``share`` of its joint samples outside the envelope is within
    the 0.5 % allowance, as the trial judges it."""
    feasible = share <= 0.005
    return {
        "trial_key": f"{ws}-{seed}",
        "cell_key": f"c{ws}",
        "cpg.omega_stance": ws,
        "cpg.omega_swing": 2.0,
        "seed_index": seed,
        "status": status,
        "distance_m": 10 * speed,
        "speed_bls": speed,
        "speed_mps": 0.58 * speed,
        "lateral_m": 0.1,
        "yaw_rad": 0.1,
        "roll_rms_rad": 0.05,
        "pitch_rms_rad": 0.05,
        "cost_of_transport": 0.8,
        "envelope_exceeded_share": share,
        "range_exceeded_share": 0.0,
        "robot.feasibility.envelope_exceeded_max": 0.005,
        "robot.feasibility.range_exceeded_max": 0.005,
        "torque_peak_nm_hip": 100.0 if not feasible else 38.0,
        "torque_peak_nm_knee": 100.0 if not feasible else 39.0,
        "feasible": feasible,
        "infeasible_cause": "" if feasible else "envelope",
        "robot.body_length.definition": "chassis length",
    }


def grid(with_feasible: bool = True) -> pd.DataFrame:
    rows = [
        row(4.0, 0, 5.0, 0.0),  # the fastest cell: one seed of two outside the envelope
        row(4.0, 1, 5.0, 0.17),
        row(3.0, 0, 4.0, 0.02),  # fast, both seeds outside
        row(3.0, 1, 4.0, 0.03),
    ]
    if with_feasible:
        rows += [row(2.0, 0, 1.5, 0.0), row(2.0, 1, 1.5, 0.004)]  # slow and inside
    return pd.DataFrame(rows)


def test_an_infeasible_fast_cell_is_never_the_best_and_is_counted_by_its_cause():
    df = grid()
    choice = select_best(df, AXES, LIMITS)
    assert choice.values == {"cpg.omega_stance": 2.0, "cpg.omega_swing": 2.0} and choice.feasible
    assert choice.speed_bls == pytest.approx(1.5) and choice.stable_cells == 1
    assert choice.excluded == {"infeasible on the robot's envelope (envelope)": 2}
    assert select_best(df.sample(frac=1, random_state=1), AXES, LIMITS) == choice  # any row order
    anyway = select_best(df, AXES, LIMITS, feasibility=False)
    assert anyway.values["cpg.omega_stance"] == 4.0 and not anyway.feasible
    assert anyway.torque_peak_nm == {"hip": 100.0, "knee": 100.0}
    assert anyway.envelope_exceeded_share == pytest.approx(0.085)
    with pytest.raises(NoStableCell, match="2 cells: infeasible on the robot's envelope"):
        select_best(grid(with_feasible=False), AXES, LIMITS)
    one = grid(with_feasible=False).iloc[2:]  # one infeasible cell left
    with pytest.raises(NoStableCell, match="1 cell: infeasible on the robot's envelope"):
        select_best(one, AXES, LIMITS)


def summary_text(df: pd.DataFrame) -> str:
    s = summarize(df, AXES, set(df["cell_key"]), len(df), Path("run"), 1.0, {"sim_steps": 0, "run": 0}, 0.01, LIMITS)
    return format_summary({**s, "results": "run/results", "skipped": len(df)})


def test_the_summary_names_the_fastest_stable_cell_as_infeasible_when_no_cell_is_feasible():
    text = summary_text(grid(with_feasible=False))
    assert "best       none: no stable cell among 2" in text
    assert (
        "stable     cpg.omega_stance=4, cpg.omega_swing=2: 5.000 BL/s (2.900 m/s), stable but INFEASIBLE on the "
        "robot's envelope: 8.5% of joint samples outside it, torque peaks hip 100, knee 100 N*m" in text
    )
    assert "none of the 2 cells is feasible on the robot's envelope" in text
    text = summary_text(grid())  # with a feasible cell: it is the best, the faster infeasible one beside it
    assert "best       cpg.omega_stance=2, cpg.omega_swing=2: 1.500 BL/s" in text
    assert "fastest    cpg.omega_stance=4, cpg.omega_swing=2: 5.000 BL/s" in text and "INFEASIBLE" in text


SETTINGS = Settings("tpe", [], 6, 0, 1, "speed", 2.0, 2)


def test_an_infeasible_point_is_a_failure_told_with_its_violation():
    fast = objective([row(4.0, 0, 5.0, 0.0), row(4.0, 1, 5.0, 0.17)], SETTINGS, LIMITS)
    assert fast.result == "infeasible: 1 envelope" and fast.violation == pytest.approx(0.165)
    assert fast.value == pytest.approx(FAILED_SPEED_BLS - 0.165)  # the penalty CMA-ES and random rank by
    inside = objective([row(2.0, 0, 1.5, 0.0), row(2.0, 1, 1.5, 0.004)], SETTINGS, LIMITS)
    assert inside.result == "stable" and inside.value == pytest.approx(1.5) and inside.violation == 0.0


@pytest.mark.parametrize("sampler", ["tpe", "cmaes", "random"])
def test_a_studys_best_is_feasible(tmp_path, sampler):
    x, y = Param("cpg.omega_swing", "float", 2.0, 4.5), Param("cpg.omega_stance", "float", 2.0, 4.5)
    settings = Settings(sampler, [x, y], 3, 0, 1, "speed", 2.0, 1)
    study = open_study(settings, tmp_path, lambda m: None)
    points = [
        [row(4.0, 0, 5.0, 0.0), row(4.0, 1, 5.0, 0.17)],  # the fastest: infeasible
        [row(2.0, 0, 1.5, 0.0), row(2.0, 1, 1.5, 0.004)],  # feasible
        [row(3.0, 0, 4.0, 0.02), row(3.0, 1, 4.0, 0.03)],  # infeasible
    ]
    for rows in points:
        number, _ = study.ask({p.key: p.distribution() for p in settings.params})
        out = objective(rows, settings, LIMITS)
        study.tell(number, out.value, out.attrs(f"p{number}"))
    study.flush()
    if sampler == "tpe":  # the sampler that reads the constraint; Optuna's own best honours it too
        assert [t.constraints["feasibility"] > 0 for t in study.trials()] == [True, False, True]
    assert study.study.best_trial.number == 1
    s = study_summary(study, settings, Progress(told=3), 1.0, tmp_path)
    assert s["best"]["number"] == 1 and math.isclose(s["best"]["value"], 1.5)
