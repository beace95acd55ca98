"""Config composition and grids: each grid expands to the right product; every bad input says what is wrong."""

import pytest
from hydra.errors import ConfigCompositionException, HydraException
from omegaconf.errors import OmegaConfBaseException
from support import BITTLE, defined_trial_key, key_of, sweep

from sweep import ConfigError, compose_config
from sweep.config.identity import HARNESS_VERSION, cell_key, trial_seed
from sweep.run.grid import cells, expand_range
from sweep.run.grid import tasks as grid_tasks
from sweep.trial.model import model_fingerprint
from sweep.trial.spec import trial_config, trial_spec


def tasks(cfg):
    return grid_tasks(cfg)


OMEGAS = (2.0, 2.5, 3.0, 3.5, 4.0, 4.5)


def test_omega_grid_is_the_papers_36_cells_at_table1():
    cfg = compose_config(["grid=omega"])
    axes, cell_list = cells(cfg)
    assert [a.key for a in axes] == ["cpg.omega_stance", "cpg.omega_swing"]
    assert [a.values for a in axes] == [OMEGAS, OMEGAS]
    assert len(cell_list) == 36
    assert {(c.values["cpg.omega_stance"], c.values["cpg.omega_swing"]) for c in cell_list} == {
        (a, b) for a in OMEGAS for b in OMEGAS
    }
    c = cell_list[7]
    assert c.config["cpg"]["omega_stance"] == c.values["cpg.omega_stance"] == c.spec.controller.spec.hopf.omega_stance
    assert (
        c.spec.controller.spec.hopf.alpha,
        c.spec.controller.spec.hopf.beta,
        c.spec.controller.spec.hopf.b,
        c.spec.controller.spec.hopf.gamma,
    ) == (20, 20, 100, 5)
    assert c.spec.controller.spec.hopf.omega_scale == 6 and c.spec.controller.spec.mapping.hip_base == 0.3
    assert len({c.key for c in cell_list}) == 36


def test_gains_grid_adds_the_mapping_gains():
    axes, cell_list = cells(compose_config(["grid=gains"]))
    assert [a.key for a in axes] == ["cpg.omega_stance", "cpg.omega_swing", "mapping.hip_range", "mapping.knee_range"]
    assert len(cell_list) == 6 * 6 * 3 * 3


def test_none_grid_is_one_point_and_takes_overrides():
    axes, cell_list = cells(compose_config(["grid=none", "cpg.omega_stance=4", "cpg.omega_swing=2.5"]))
    assert axes == [] and len(cell_list) == 1
    assert cell_list[0].spec.controller.spec.hopf.omega_swing == 2.5


def test_axes_can_be_overridden_from_the_command_line():
    _, c = cells(compose_config(["grid.axes.cpg.omega_swing=[2,3]"]))
    assert len(c) == 12
    _, c = cells(compose_config(["grid.axes.cpg.omega_stance={start:2,stop:3,step:0.5}"]))
    assert len(c) == 3 * 6
    axes, c = cells(compose_config(["+grid.axes.mapping.hip_range=[0.2,0.3]"]))
    assert axes[-1].key == "mapping.hip_range" and len(c) == 72
    assert {x.spec.controller.spec.mapping.hip_range for x in c} == {0.2, 0.3}


def test_seeds_per_cell_are_derived_from_cell_and_index_and_repeat():
    cfg = compose_config(["grid=none", "seeds=3"])
    _, _, t1 = tasks(cfg)
    _, _, t2 = tasks(compose_config(["grid=none", "seeds=3"]))
    assert [t.seed for t in t1] == [t.seed for t in t2]
    assert len({t.seed for t in t1}) == 3
    tc = trial_config(cfg)
    assert t1[0].seed == trial_seed(tc, 0)
    model = model_fingerprint(t1[0].spec.robot)
    assert t1[0].key == defined_trial_key(tc, t1[0].seed, model)
    # the key ignores int/float spelling and key order, and changes with any trial parameter
    assert key_of(tc, 1) == key_of({k: tc[k] for k in reversed(list(tc))}, 1)
    other = trial_config(compose_config(["grid=none", "mapping.knee_range=0.9"]))
    assert key_of(tc, 1) != key_of(other, 1)
    assert key_of(tc, 1, "urdf-a") != key_of(tc, 1, "urdf-b")  # another model file or engine


@pytest.mark.parametrize(
    "override",
    ["trial.record=true", "robot.body_length.definition=another label"],
)
def test_keys_ignore_what_does_not_change_the_simulation(override):
    base = trial_config(compose_config(["grid=none"]))
    changed = trial_config(compose_config(["grid=none", override]))
    assert changed != base
    assert key_of(base, 1) == key_of(changed, 1) and cell_key(base) == cell_key(changed)


def test_bittle_firmware_notes_do_not_change_the_keys():
    base = trial_config(compose_config(list(BITTLE)))
    changed = trial_config(compose_config([*BITTLE, "robot.firmware.source=edited"]))
    assert cell_key(base) == cell_key(changed)


def test_the_firmware_joint_map_is_in_the_keys_only_of_a_controller_that_reads_it():
    def key(*overrides):
        return cell_key(trial_config(compose_config([*BITTLE, *overrides])))

    skill = ["controller=skill"]
    assert key(*skill) != key(*skill, "robot.firmware.hip_offset_deg=2")  # the skill's frames move by 2 deg
    assert key(*skill) == key(*skill, "robot.firmware.source=edited")  # a note
    assert key() == key("robot.firmware.hip_offset_deg=2")  # the CPG never reads the firmware's map


def test_the_model_file_is_part_of_the_trial_key(tmp_path):
    import shutil

    from sweep.trial.model import PROJECT_ROBOTS

    copy = tmp_path / "bittle.urdf"
    shutil.copy(PROJECT_ROBOTS / "bittle" / "bittle.urdf", copy)
    robot = trial_spec(compose_config(["robot=bittle", f"robot.urdf_root={tmp_path}", "robot.urdf=bittle.urdf"])).robot
    before = model_fingerprint(robot)
    copy.write_text(copy.read_text().replace('value="0.1867"', 'value="0.2000"'))
    assert model_fingerprint(robot) != before


def test_range_includes_stop_without_float_drift():
    assert expand_range("a", {"start": 2.0, "stop": 4.5, "step": 0.5}) == OMEGAS
    assert expand_range("a", {"start": 0.1, "stop": 0.3, "step": 0.1}) == (0.1, 0.2, 0.3)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["cpg.omega_swing=-2"], r"cpg\.omega_swing must be > 0, got -2\.0"),
        (
            ["grid.axes.cpg.omega_swing=[2,-1]"],
            r"cpg\.omega_swing must be > 0, got -1\.0 \(in grid cell .*omega_swing=-1",
        ),
        (["trial.duration_s=-3"], r"trial\.duration_s must be > 0, got -3\.0"),
        (["seeds=0"], r"seeds must be an integer >= 1, got 0"),
        (["+grid.axes.cpg.omega_swingg=[1]"], r"grid\.axes\.cpg\.omega_swingg must name an existing config key"),
        (["+grid.axes.seeds=[1,2]"], r"grid\.axes\.seeds must be a key inside one of controller, gait, cpg"),
        (
            ["grid.axes.cpg.omega_stance={start:2,stop:3,step:0}"],
            r"grid\.axes\.cpg\.omega_stance\.step must be > 0, got 0",
        ),
        (["grid.axes.cpg.omega_stance=[]"], r"grid\.axes\.cpg\.omega_stance must list at least one value"),
        (["+grid.axes.mapping.hip_range=[a,b]"], r"mapping\.hip_range must be a number, got 'a' \(in grid cell"),
    ],
)
def test_bad_values_are_rejected_before_any_trial(overrides, message):
    with pytest.raises(ConfigError, match=message):
        tasks(compose_config(overrides))


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        (["cpg.omega_swingg=3"], "omega_swingg"),
        (["cpg.omega_swing=fast"], "cpg.omega_swing"),
        (["gait=gallop"], "gait"),
    ],
)
def test_typos_wrong_types_and_unknown_gaits_are_hydra_errors_naming_the_key(overrides, fragment):
    with pytest.raises((ConfigCompositionException, HydraException, OmegaConfBaseException)) as exc:
        compose_config(overrides)
    assert fragment in str(exc.value)


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["cpg.omega_swingg=3"], ["cpg.omega_swingg is not a config key (did you mean cpg.omega_swing"]),
        (["cpg.omega_swing=3"], ["would be replaced by the grid's axis over cpg.omega_swing", "grid=none"]),
        (["cpg.omega_swing=fast"], ["cpg.omega_swing", "fast"]),
        (["gait=gallop"], ["gait", "gallop", "trot"]),
        (["seeds=0"], ["seeds must be an integer >= 1, got 0"]),
        (["trial.duration_s=-1"], ["trial.duration_s must be > 0, got -1.0"]),
        (["cpg.omega_stance=0"], ["cpg.omega_stance must be > 0, got 0.0"]),
        (["backend=spark"], ["backend must be one of loky, dask, got 'spark'"]),
    ],
)
@pytest.mark.slow
def test_the_command_line_names_the_key_and_exits_non_zero(tmp_path, args, fragments):
    proc = sweep(tmp_path / "run", *args, expect=2)  # refused before any trial: exit 2
    text = proc.stdout + proc.stderr
    for fragment in fragments:
        assert fragment in text, text
    assert not (tmp_path / "run" / "results").exists() or not list((tmp_path / "run" / "results").glob("*.parquet"))


def test_generated_configs_use_the_same_run_directory_pattern_as_config_yaml():
    from omegaconf import OmegaConf

    from sweep.config.compose import CONF_DIR, hydra_run_settings

    hydra = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "config.yaml"), resolve=False)["hydra"]
    assert hydra == hydra_run_settings() and hydra["run"]["dir"].startswith("outputs/")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["cpg.omega_swingg=3"], r"cpg\.omega_swingg is not a config key \(did you mean cpg\.omega_swing"),
        (
            ["robot.motor.forse_nm=3"],
            r"robot\.motor\.forse_nm is not a config key \(did you mean robot\.motor\.force_nm",
        ),
        (["robot=bittlee"], r"robot must be one of bittle, laikago \(files in conf/robot/\), got 'bittlee'"),
        (
            ["grid.axes.mapping.hip_range=[0.2]"],
            r"not an axis of grid 'omega' .* write \+grid\.axes\.mapping\.hip_range",
        ),
        (["grid=gains", "grid.axes.mapping.hip_rang=[0.2]"], r"not an axis of grid 'gains'"),
    ],
)
def test_override_keys_are_checked_before_hydra_with_suggestions(argv, message):
    from sweep.overrides import check_overrides

    with pytest.raises(ConfigError, match=message):
        check_overrides(argv)


def test_valid_overrides_pass_the_precheck():
    from sweep.overrides import check_overrides

    check_overrides(
        [
            "robot=bittle",
            "robot.legs.LF.hip=x",
            "grid=gains",
            "grid.axes.mapping.hip_range=[0.2]",
            "+grid.axes.a.b=[1]",
            "seeds=2",
            "dask.address=tcp://127.0.0.1:1",
            "hydra.run.dir=/tmp/x",
            "--config-dir",
            "/tmp",
            "stability.yaw_max_rad=1",
        ]
    )


def test_a_fixed_value_for_a_swept_key_is_refused():
    from sweep.run.grid import axis_conflicts

    with pytest.raises(ConfigError, match=r"cpg\.omega_swing=3 would be replaced by the grid's axis"):
        axis_conflicts(["cpg.omega_swing=3"], ["cpg.omega_stance", "cpg.omega_swing"])
    axis_conflicts(["cpg.omega_swing=3"], ["cpg.omega_stance"])


@pytest.mark.slow
def test_schemas_hold_types_only_so_every_value_is_said_once_in_the_yaml_files():
    """A default in a schema dataclass and a value in a shipped YAML file drift apart (they did: roll_max_rad
    0.6 vs 0.55). Schemas carry types; values live in conf/, and every shipped option composes and checks."""
    import dataclasses

    from omegaconf import MISSING

    from sweep.config import schema
    from sweep.config.compose import options
    from sweep.trial.controllers import CONTROLLERS

    classes = [c for c in vars(schema).values() if dataclasses.is_dataclass(c)]
    classes += [c.schema for c in CONTROLLERS.values()]
    with_values = [
        f"{c.__name__}.{f.name} = {f.default!r}"
        for c in classes
        for f in dataclasses.fields(c)
        if f.default is not MISSING and f.default is not dataclasses.MISSING
    ]
    assert with_values == []
    for group in ("robot", "gait", "cpg", "mapping", "sim", "trial", "perturb", "controller"):
        for option in options(group):
            bittle_only = group in ("cpg", "mapping", "sim") and option == "bittle" or option == "skill"
            extra = ["robot=bittle"] if bittle_only else []  # OpenCat skills need an OpenCat robot
            trial_spec(compose_config(["grid=none", *extra, f"{group}={option}"]))


def test_the_harness_version_is_part_of_the_trial_key(monkeypatch):
    import sweep.config.identity

    tc = trial_config(compose_config(["grid=none"]))
    before = key_of(tc, 1)
    monkeypatch.setattr(sweep.config.identity, "HARNESS_VERSION", HARNESS_VERSION + 1)
    assert key_of(tc, 1) != before


def test_seeds_do_not_depend_on_the_perturbation_so_a_push_is_compared_on_the_same_starts():
    base = trial_config(compose_config(["grid=none"]))
    pushed = trial_config(compose_config(["grid=none", "perturb.push_dv=[0,0.5,0]"]))
    other_cell = trial_config(compose_config(["grid=none", "cpg.omega_swing=3"]))
    assert cell_key(base) != cell_key(pushed)
    assert trial_seed(base, 0) == trial_seed(pushed, 0) != trial_seed(other_cell, 0)


def test_a_huge_grid_is_refused_from_its_axis_lengths_before_any_cell_is_built(monkeypatch):
    import sweep.run.grid as grid

    cfg = compose_config(["grid.axes.cpg.omega_stance=0.1:100:0.01", "grid.axes.cpg.omega_swing=0.1:100:0.01"])

    def no_cell(*args, **kwargs):
        raise AssertionError("a cell was built")

    monkeypatch.setattr(grid, "trial_spec", no_cell)  # refused from the axes' lengths alone (no wall-clock bound)
    with pytest.raises(ConfigError, match=r"at most 1000000 trials, got 299\d+ \(999\d x 999\d cells x 3 seeds\)"):
        cells(cfg, 3)
