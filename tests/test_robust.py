"""The robustness suite (analysis/robust.py) and robust selection (sweep/run/selection.py, best --objective)."""

import shutil

import pandas as pd
import pytest
import yaml
from matplotlib.image import imread
from support import ANY_MOTORS, BITTLE, sweep
from test_analysis import AXES, LOOSE, synthetic

from analysis import robust
from analysis.best import main as best_main
from analysis.run import RunError
from sweep import compose_config, trial_spec
from sweep.config.compose import CONF_DIR
from sweep.run.selection import select_best


@pytest.mark.parametrize("robot", ["laikago", "bittle"])
def test_every_condition_of_the_shipped_suites_is_a_valid_config_of_its_robot(robot):
    suite = robust.load_suite(robust.suite_path(robot))
    assert suite.robot == robot and suite.seeds == 10 and robust.NOMINAL in suite.conditions
    assert 12 <= len(suite.conditions) <= 18
    base = compose_config(["grid=none", f"robot={robot}"])
    for name, overrides in suite.conditions.items():
        cfg = robust.condition_config(base, overrides, suite.seeds, robust.nominal_perturb())
        spec = trial_spec(cfg)  # ConfigError naming the key if a level is out of range
        assert name == robust.NOMINAL or overrides, name
        assert spec.perturb.config.randomize == {}
    text = robust.suite_path(robot).read_text()
    assert "Sources" in text or "from" in text  # levels are cited in the file


def test_a_suite_file_is_checked_naming_the_file_and_the_key(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text(yaml.safe_dump({"robot": "laikago", "seeds": 3, "conditions": {"push": {"perturb.push_dv": [1]}}}))
    with pytest.raises(RunError, match="must include 'nominal'"):
        robust.load_suite(bad)
    bad.write_text(yaml.safe_dump({"robot": "laikago", "seeds": 0, "conditions": {"nominal": {}}}))
    with pytest.raises(RunError, match="seeds must be >= 1"):
        robust.load_suite(bad)
    bad.write_text(yaml.safe_dump({"robot": "laikago", "seeds": 2, "conditions": {"nominal": {}, "x": {"slope": 1}}}))
    with pytest.raises(RunError, match=r"conditions\.x\.slope must be a dotted config key"):
        robust.load_suite(bad)
    with pytest.raises(RunError, match="no robustness suite"):
        robust.load_suite(tmp_path / "nope.yaml")


def test_robust_selection_ranks_by_survival_weighted_speed():
    df = synthetic(
        [
            (2.0, 2.0, 0, "ok", 5, 3.0, 0.1),  # fastest, but half its seeds fell
            (2.0, 2.0, 1, "fell", 1, 3.0, 0.1),
            (3.0, 2.0, 0, "ok", 4, 2.0, 0.1),  # slower, every seed up: 2.0 > 0.5 x 3.0
            (3.0, 2.0, 1, "ok", 4, 2.0, 0.1),
            (2.0, 3.0, 0, "fell", 1, 4.0, 0.1),  # nobody up
            (2.0, 3.0, 1, "fell", 1, 4.0, 0.1),
        ]
    )
    fast = select_best(df, AXES, LOOSE)
    assert fast.values == {"cpg.omega_stance": 3.0, "cpg.omega_swing": 2.0}  # the only cell with every seed up
    choice = select_best(df, AXES, LOOSE, objective="robust")
    assert choice.values == {"cpg.omega_stance": 3.0, "cpg.omega_swing": 2.0} and choice.score == pytest.approx(2.0)
    df.loc[df["cell_key"] == "3.0-2.0", "speed_bls"] = 1.2  # now 0.5 x 3.0 = 1.5 beats 1.2
    choice = select_best(df, AXES, LOOSE, objective="robust")
    assert choice.values == {"cpg.omega_stance": 2.0, "cpg.omega_swing": 2.0}
    assert choice.survival == 0.5 and choice.score == pytest.approx(1.5) and choice.objective == "robust"
    assert choice.excluded == {"a seed failed or none stayed up": 1}
    with pytest.raises(ValueError, match="objective must be one of speed, robust"):
        select_best(df, AXES, LOOSE, objective="fastest")


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    """A short suite (nominal, a push, a payload; 2 seeds, 2 s) on a short Laikago trot."""
    folder = tmp_path_factory.mktemp("robust")
    cfg = compose_config(["grid=none", "cpg.omega_stance=3.5", "cpg.omega_swing=4.5", "trial.duration_s=2", "n_jobs=2"])
    best = folder / "best.yaml"
    from omegaconf import OmegaConf

    best.write_text(OmegaConf.to_yaml(cfg))
    suite = folder / "mini.yaml"
    suite.write_text(
        yaml.safe_dump(
            {
                "robot": "laikago",
                "seeds": 2,
                "conditions": {
                    "nominal": {},
                    "push_side_5": {"perturb.push_dv": [0.0, 5.0, 0.0], "perturb.push_at_s": 0.5},
                    "heavy": {"perturb.added_mass_frac": 0.5},
                },
            },
            sort_keys=False,
        )
    )
    out = folder / "suite"
    assert robust.main([str(best), "--suite", str(suite), "--out", str(out)]) == 0
    return best, suite, out


def test_a_suite_whose_push_falls_after_the_trial_is_refused_before_any_trial(tmp_path, capsys):
    """A 2 s trial pushed at 3 s would pass the push condition unpushed: every condition is checked first."""
    from omegaconf import OmegaConf

    best = tmp_path / "best.yaml"
    best.write_text(OmegaConf.to_yaml(compose_config(["grid=none", "trial.duration_s=2"])))
    suite = tmp_path / "late.yaml"
    late = {"perturb.push_dv": [0.0, 1.0, 0.0], "perturb.push_at_s": 3.0}
    conditions = {"nominal": {}, "heavy": {"perturb.added_mass_frac": 0.5}, "push_late": late}
    suite.write_text(yaml.safe_dump({"robot": "laikago", "seeds": 1, "conditions": conditions}, sort_keys=False))
    out = tmp_path / "suite"
    assert robust.main([str(best), "--suite", str(suite), "--out", str(out)]) == robust.EXIT_REFUSED == 2
    err = capsys.readouterr().err
    assert "condition 'push_late'" in err and "perturb.push_at_s must be within the trial's run phase" in err
    assert not out.exists()  # no condition ran, the nominal and heavy ones included


@pytest.mark.slow
def test_only_adds_to_the_table_and_each_line_counts_what_the_table_counts(suite_run, tmp_path, capsys):
    """--only reruns a condition without dropping the others' rows; --seeds 1 on a folder holding 2 seeds a
    condition counts 1 seed everywhere (the line said "2 of 2 up" where the CSV counted another number)."""
    best, suite, out = suite_run
    copy = tmp_path / "suite"
    shutil.copytree(out, copy)
    capsys.readouterr()
    assert robust.main([str(best), "--suite", str(suite), "--out", str(copy), "--only", "heavy", "--seeds", "1"]) == 0
    err = capsys.readouterr().err
    table = pd.read_csv(copy / robust.CSV_NAME)
    assert list(table["condition"]) == ["nominal", "push_side_5", "heavy"] and set(table["seeds"]) == {1}
    assert "heavy: 1 of 1 up (0 run now" in err and "nominal: 1 of 1 up (0 run now" in err


@pytest.mark.slow
def test_the_suite_writes_its_table_and_figure_into_its_own_run_directory(suite_run, capsys):
    _, _, out = suite_run
    table = pd.read_csv(out / robust.CSV_NAME)
    assert list(table["condition"]) == ["nominal", "push_side_5", "heavy"]
    assert {"condition", "survival", "speed_retained", "heading_change_rad", "fall_causes", "push_n_s"} <= set(table)
    t = table.set_index("condition")
    assert t.loc["nominal", "survival"] == 1.0 and t.loc["nominal", "speed_retained"] == pytest.approx(1.0)
    assert t.loc["push_side_5", "survival"] == 0.0 and "roll" in t.loc["push_side_5", "fall_causes"]
    assert t.loc["push_side_5", "push_n_s"] == pytest.approx(5 * 25.567, rel=1e-3)
    assert t.loc["heavy", "mass_kg"] == pytest.approx(1.5 * 25.567, rel=1e-3)
    assert t.loc["heavy", "survival"] == 1.0 and 0.5 < t.loc["heavy", "speed_retained"] < 1.5
    img = imread(out / robust.PNG_NAME)
    assert img.shape[0] > 200
    for name in ("nominal", "push_side_5", "heavy"):  # each condition is a run of its own (config, results)
        assert (out / name / "config.yaml").is_file() and (out / name / "results").is_dir()


@pytest.mark.slow
def test_the_suite_resumes_what_is_missing_and_reruns_nothing_that_is_done(suite_run, capsys):
    best, suite, out = suite_run
    names = ["nominal", "push_side_5", "heavy"]

    def per_condition(said: list[str]) -> list[str]:
        """The line the suite says for each condition, in order: '[1/3] nominal: 2 of 2 up (0 run now, ...'."""
        lines = [line for line in said if line.startswith("[")]
        assert [line.split(" ")[1] for line in lines] == [f"{n}:" for n in names], said
        return lines

    lines = []
    robust.run_suite(best, robust.load_suite(suite), out=out, say=lines.append)
    assert all("of 2 up (0 run now" in line for line in per_condition(lines)), lines
    more = []
    robust.run_suite(best, robust.load_suite(suite), seeds=3, out=out, say=more.append)
    assert all("of 3 up (1 run now" in line for line in per_condition(more)), more  # only the third seeds


def test_the_suite_refuses_another_robots_config_and_unknown_conditions(config_file, tmp_path):
    bittle = config_file(BITTLE)
    with pytest.raises(RunError, match="is the suite of the laikago, the config is of the bittle"):
        robust.run_suite(bittle, robust.load_suite(CONF_DIR / "robust" / "laikago.yaml"), out=tmp_path / "x")
    laikago = config_file(["grid=none"], name="l.yaml")
    with pytest.raises(RunError, match="--only: no condition 'moon'"):
        robust.run_suite(laikago, only=["moon"], out=tmp_path / "y")


@pytest.mark.slow
def test_make_best_robust_objective_writes_best_yaml(tmp_path, capsys):
    """A randomised two-cell sweep, then analysis.best --objective robust."""
    run = tmp_path / "run"
    args = [
        *ANY_MOTORS,
        "grid.axes.cpg.omega_stance=[3.5,4.5]",
        "grid.axes.cpg.omega_swing=[4.5]",
        "seeds=2",
        "trial.duration_s=3",  # randomize=laikago pushes from 2 s on
        "randomize=laikago",
        "progress=false",
    ]
    sweep(run, *args)
    status = best_main(
        [
            str(run),
            "--objective",
            "robust",
            "--lateral-max-frac",
            "10",
            "--yaw-max",
            "3",
            "--roll-rms-max",
            "1",
            "--pitch-rms-max",
            "1",
        ]
    )
    out = capsys.readouterr()
    if status == 0:
        assert "by the robust objective" in out.out and (run / "best.yaml").is_file()
        assert "by the robust objective" in (run / "best.yaml").read_text()
    else:  # every seed of both cells fell: said so, nothing written
        assert "none stayed up" in out.err and not (run / "best.yaml").exists()


def condition_rows(statuses: list[str], feasible: list[bool], causes: list[str]) -> pd.DataFrame:
    """One condition's rows: a status, feasibility and cause per seed, the other columns plain."""
    n = len(statuses)
    return pd.DataFrame(
        {
            "status": statuses,
            "speed_bls": [1.0] * n,
            "yaw_rad": [0.1] * n,
            "lateral_m": [0.1] * n,
            "distance_m": [5.0] * n,
            "push_impulse_n_s": [0.0] * n,
            "mass_kg": [25.0] * n,
            "fall_time_s": [float("nan")] * n,
            "fall_cause": [""] * n,
            "feasible": feasible,
            "infeasible_cause": causes,
        }
    )


def test_a_condition_meets_the_bar_only_with_its_seeds_up_and_feasible(tmp_path):
    """All ten seeds up at the nominal speed, but three outside the robot's envelope: not met."""
    up = ["ok"] * 10
    row = robust.condition_row(condition_rows(up, [True] * 7 + [False] * 3, [""] * 7 + ["envelope"] * 3), 1.0)
    assert row["survival"] == 1.0 and row["feasible_share"] == pytest.approx(0.7)
    assert row["up_feasible"] == pytest.approx(0.7) and row["infeasible_causes"] == "envelope 3"
    fell = condition_rows(["fell"] + ["ok"] * 9, [True] * 10, [""] * 10)
    assert robust.condition_row(fell, 1.0)["up_feasible"] == pytest.approx(0.9)  # up and feasible, both
    frames = {
        robust.NOMINAL: condition_rows(up, [True] * 10, [""] * 10),
        "infeasible": condition_rows(up, [True] * 7 + [False] * 3, [""] * 7 + ["envelope"] * 3),
        "old_rows": condition_rows(up, [True] * 10, [""] * 10).drop(columns=["feasible", "infeasible_cause"]),
    }
    for name, df in frames.items():
        results = tmp_path / name / "results"
        results.mkdir(parents=True)
        df = df.assign(seed_index=range(10), trial_key=[f"{name}-{i}" for i in range(10)])
        df.to_parquet(results / "results.parquet")
    table = robust.suite_table(tmp_path, list(frames), 10).set_index("condition")
    assert list(table["meets"]) == [True, False, True]  # rows that do not say count as feasible
    assert list(table["feasible_share"]) == [1.0, pytest.approx(0.7), 1.0]
    assert {"feasible_share", "infeasible_causes"} <= set(robust.SHOWN)
    line = "2 of 3 conditions keep >= 90% of seeds up and feasible at >= 70% of the nominal speed"
    assert robust.bar_line(table) == line
    fig = robust.draw_suite(table.reset_index(), "t")
    assert "feasible (share of seeds inside the envelope)" in [t.get_text() for t in fig.axes[0].get_legend().texts]


def test_every_suite_file_shipped_is_a_valid_suite_of_its_robot():
    """Every conf/robust/*.yaml (the standard suites and any added beside them) loads and composes."""
    paths = sorted((CONF_DIR / "robust").glob("*.yaml"))
    assert len(paths) >= 2
    for path in paths:
        suite = robust.load_suite(path)
        base = compose_config(["grid=none", f"robot={suite.robot}"])
        for name, overrides in suite.conditions.items():
            cfg = robust.condition_config(base, overrides, suite.seeds, robust.nominal_perturb())
            assert trial_spec(cfg).perturb.config.randomize == {}, f"{path.name}: {name}"


def test_a_condition_that_does_not_apply_is_a_row_saying_so_never_met(tmp_path):
    """latency_40ms on a board-played gait was bit-identical to nominal and counted as met."""
    results = tmp_path / robust.NOMINAL / "results"
    results.mkdir(parents=True)
    nominal = condition_rows(["ok"] * 3, [True] * 3, [""] * 3)
    nominal.assign(seed_index=range(3), trial_key=[f"n-{i}" for i in range(3)]).to_parquet(results / "r.parquet")
    why = robust.NOT_APPLICABLE + "perturb.latency_s delays the host's commands"
    table = robust.suite_table(tmp_path, [robust.NOMINAL, "latency_40ms"], 3, {"latency_40ms": why})
    row = table.set_index("condition").loc["latency_40ms"]
    assert not row["meets"] and row["seeds"] == 0 and row["note"] == why
    line = "1 of 1 conditions keep >= 90% of seeds up and feasible at >= 70% of the nominal speed"
    assert robust.bar_line(table) == line + " (1 not applicable to this gait: latency_40ms)"
    table.to_csv(tmp_path / robust.CSV_NAME, index=False)
    assert robust.bar_line(pd.read_csv(tmp_path / robust.CSV_NAME)) == robust.bar_line(table)
    robust.draw_suite(table, "t")
