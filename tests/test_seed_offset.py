"""``seed_offset``: a cell's trials start at that seed index, so that a result can be checked on seeds it
was not chosen on; 0 is the seeds every run used before the key existed."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf
from support import defined_trial_key, sweep

from sweep import compose_config
from sweep.config.errors import ConfigError
from sweep.config.identity import trial_seed
from sweep.run.grid import tasks
from sweep.run.search.space import check_settings
from sweep.run.search.study import identity_of
from sweep.trial.model import model_fingerprint
from sweep.trial.spec import trial_config, trial_spec

ONE = ["grid=none", "progress=false"]


def keys(*overrides: str) -> list[tuple[int, int, str]]:
    """(seed index, seed, trial key) of every trial of the config."""
    return [(t.seed_index, t.seed, t.key) for t in tasks(compose_config([*ONE, *overrides]))[2]]


def test_seed_offset_zero_is_the_trials_of_a_config_without_the_key():
    cfg = compose_config([*ONE, "seeds=3"])
    assert cfg.seed_offset == 0
    without = OmegaConf.to_container(cfg)
    del without["seed_offset"]  # a config saved before the key existed
    old = tasks(OmegaConf.create(without))[2]
    assert [(t.seed_index, t.key) for t in old] == [(i, k) for i, _, k in keys("seeds=3")]
    base = trial_config(cfg)
    model = model_fingerprint(old[0].spec.robot)
    # the definition of a key and a seed, as before: index i of the cell, its seed, the model
    assert [t.key for t in old] == [defined_trial_key(base, trial_seed(base, i), model) for i in range(3)]


def test_an_offset_runs_the_later_seeds_of_the_same_cell():
    five = keys("seeds=5")
    assert keys("seeds=2", "seed_offset=3") == five[3:]
    assert keys("seeds=2", "seed_offset=100")[0][0] == 100
    assert not {k for *_, k in keys("seeds=3", "seed_offset=3")} & {k for *_, k in keys("seeds=3")}


@pytest.mark.parametrize("value", [-1, 1.5, True, "x"])
def test_a_bad_offset_is_refused_naming_the_key(value):
    cfg = OmegaConf.create(OmegaConf.to_container(compose_config(ONE)))  # untyped: as a saved config.yaml reads
    cfg.seed_offset = value
    with pytest.raises(ConfigError, match=rf"^seed_offset must be an integer >= 0 .*got {value!r}$"):
        tasks(cfg)


def test_the_command_line_refuses_a_bad_offset_before_any_trial(tmp_path):
    run = tmp_path / "run"
    proc = sweep(run, *ONE, "seed_offset=-2", expect=2)
    assert proc.stderr.strip() == (
        "error: seed_offset must be an integer >= 0 (the index of each cell's first seed), got -2"
    ), proc.stderr
    assert not run.exists()
    proc = sweep(run, *ONE, "seed_offset=abc", expect=2)
    assert proc.stderr.strip() == "error: seed_offset must be an integer, got 'abc'", proc.stderr


@pytest.mark.slow
def test_a_run_stores_the_offset_seeds_and_the_study_knows_its_offset(tmp_path):
    run = tmp_path / "run"
    short = ("trial.settle_s=0.1", "trial.duration_s=0.1")
    sweep(run, *ONE, "seeds=2", "seed_offset=7", *short, "n_jobs=1")
    import pandas as pd

    df = pd.read_parquet(run / "results")
    assert sorted(df["seed_index"]) == [7, 8]
    assert sorted(df["trial_key"]) == sorted(k for *_, k in keys("seeds=2", "seed_offset=7", *short))
    # a study: the offset is part of what the study is, absent at 0 (studies started before the key resume)
    study = compose_config(["search=random", "seeds=2", "seed_offset=7"])
    settings = check_settings(study, trial_config(study))
    assert settings.seed_offset == 7 and settings.identity()["seed_offset"] == 7
    plain = compose_config(["search=random", "seeds=2"])
    assert check_settings(plain, trial_config(plain)).identity()["seed_offset"] is None
    old = OmegaConf.to_container(plain)
    del old["seed_offset"]
    assert identity_of(OmegaConf.create(old), old["search"])["seed_offset"] is None
    assert identity_of(study, OmegaConf.to_container(study.search))["seed_offset"] == 7


@pytest.mark.parametrize(
    "overrides",
    [
        ["grid=omega"],
        ["grid=gains", "seed_offset=5"],
        ["robot=bittle", "grid=none"],
        ["robot=bittle", "controller=skill", "grid=skills"],
        ["robot=bittle", "robot.delivery=skill", "robot.board.balance=true", "grid=none"],
        ["gait=walk", "grid=none", "controller=cpg_feedback"],
        ["gait=walk", "grid=omega", "controller=cpg_feedback", "+grid.axes.gait.name=[walk,trot]"],
        ["grid=omega", "+grid.axes.mapping.hip_range=[0.2,0.3]", "+grid.axes.sim.solver_iterations=[50,60]"],
        ["robot=bittle", "controller=skill", "grid=none", "+grid.axes.robot.board.run_delay_ms=[4,8]"],
    ],
)
def test_the_keys_a_grid_plans_are_those_of_the_definitions(overrides):
    """tasks() derives each cell's keys and seeds in one pass (sweep.config.identity.cell_trials): they must be
    those of cell_key, trial_seed and trial_key, one trial at a time."""
    from sweep.config.identity import cell_key
    from sweep.run.grid import model_key

    cfg = compose_config([*overrides, "seeds=2"])
    _, cells, planned = tasks(cfg)
    by_cell = {c.key: c for c in cells}
    for t in planned:
        cell = by_cell[t.cell_key]
        model = model_key(cell.spec)
        assert t.cell_key == cell_key(cell.config)
        assert t.seed == trial_seed(cell.config, t.seed_index)
        assert t.key == defined_trial_key(cell.config, t.seed, model)
    for cell in cells:  # checked with the groups it shares with the fixed config taken from its spec: the same spec
        assert repr(cell.spec) == repr(trial_spec(cell.config))
