"""Command-line refusals that must be one line naming the key: what the schema has, and where."""

import signal
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from support import wait_for_parts

from sweep import ConfigError
from sweep.overrides import check_overrides


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (  # a group of keys given a scalar: Hydra's answer was a multi-line structured-config error
            ["robot=bittle", "robot.board=immediate"],
            "robot.board holds the keys name, pass_s, loop_ms, skill_pass_ms, run_delay_ms, link_latency_s, balance, "
            "got 'immediate': "
            "set one of them, e.g. "
            "robot.board.name=immediate",
        ),
        (  # a key of another controller: name the controllers that have it, not the key itself as a suggestion
            ["controller.heading_gain=1"],
            "controller.heading_gain is not a key of controller=cpg; it is a key of controller=cpg_feedback, "
            "controller=cpg_imu",
        ),
        (["cpg.omega_stnce=3"], "cpg.omega_stnce is not a config key (did you mean cpg.omega_stance"),
        (["search=tpe", "~search.space"], "search.space cannot be replaced or deleted as a whole"),  # 7 Hydra lines
        (["search=tpe", "search.space={}"], "search.space cannot be replaced or deleted as a whole"),  # kept silently
        (  # the Laikago's 1 m/s pushes on a 0.27 kg robot
            ["robot=bittle", "randomize=laikago"],
            "randomize=laikago holds the ranges of robot=laikago, got robot=bittle: use randomize=bittle",
        ),
    ],
)
def test_a_key_that_is_not_there_is_refused_saying_where_it_is(argv, message):
    with pytest.raises(ConfigError) as err:
        check_overrides(argv)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    assert "did you mean controller.heading_gain" not in str(err.value)


def test_a_group_of_keys_takes_null_or_its_keys():
    check_overrides(["search=tpe", "~search.space.cpg.omega_swing"])  # one key out of the default space
    check_overrides(["robot=bittle", "randomize=bittle"])
    check_overrides(["robot=bittle", "robot.board=null"])
    check_overrides(["robot=bittle", "robot.board.name=immediate"])
    check_overrides(["controller=cpg_feedback", "controller.heading_gain=1"])


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("\x00\x01garbage: [", "is not a YAML config"),
        ("a: 1\n", "is not a run's config (no robot group)"),
    ],
)
def test_the_robust_suite_refuses_a_target_that_is_not_a_config_in_one_line(tmp_path, capsys, content, message):
    from analysis import robust

    target = tmp_path / "best.yaml"
    target.write_text(content)
    assert robust.main([str(target)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and not (tmp_path / "robust").exists()


def test_a_missing_suite_file_is_refused_naming_the_shipped_suites(tmp_path, capsys):
    from analysis import robust

    assert robust.main([str(tmp_path), "--suite", str(tmp_path / "nope.yaml")]) == 2
    err = capsys.readouterr().err
    assert "no robustness suite at" in err and "robust/laikago.yaml" in err and "(suites: none)" not in err


@pytest.mark.slow
def test_a_robust_suite_stopped_by_sigterm_says_so_in_one_line_and_keeps_its_trials(tmp_path):
    """SIGTERM mid-suite: exit 143, one line saying what was kept, no traceback (it printed only "Terminated")."""
    from omegaconf import OmegaConf

    from sweep import compose_config

    best = tmp_path / "best.yaml"
    best.write_text(OmegaConf.to_yaml(compose_config(["grid=none", "trial.duration_s=3", "n_jobs=1"])))
    suite = tmp_path / "two.yaml"
    heavy = {"perturb.added_mass_frac": 0.5}
    suite.write_text(yaml.safe_dump({"robot": "laikago", "seeds": 8, "conditions": {"nominal": {}, "heavy": heavy}}))
    out = tmp_path / "suite"
    proc = subprocess.Popen(
        [sys.executable, "-m", "analysis.robust", str(best), "--suite", str(suite), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_parts(out / "nominal", 1, timeout_s=300)  # a trial stored: the suite is under way
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-2000:]
    assert "terminated (SIGTERM): the finished trials are kept" in err and "Traceback" not in err
    assert list((out / "nominal" / "results").glob("*.parquet"))


def test_a_grid_over_keys_the_controller_does_not_read_is_refused_naming_the_controller():
    """controller=skill with the default grid=omega ran one skill 108 times as 36 "cells"."""
    from sweep import compose_config
    from sweep.run.grid import cells

    with pytest.raises(ConfigError, match=r"grid\.axes\.cpg\.omega_stance: controller=skill does not read the cpg"):
        cells(compose_config(["robot=bittle", "controller=skill"]))
    mapping = ["robot=bittle", "controller=skill", "grid=none", "+grid.axes.mapping.hip_range=[0.1,0.2]"]
    with pytest.raises(ConfigError, match=r"controller=skill does not read the mapping group \(it reads none of"):
        cells(compose_config(mapping))
    _, skill_cells = cells(compose_config(["robot=bittle", "controller=skill", "grid=skills"]))
    assert len(skill_cells) == 12  # six gaits x two boards


def test_the_replay_does_not_call_a_skill_closed_loop(tmp_path):
    """controller=skill is open loop: the refusal says the firmware plays Petoi's tables itself (it said "closes
    its loop through the robot's senses")."""
    from support import resolved_config

    from bittle.config_file import load_config
    from bittle.plan import make_plan

    path = resolved_config(tmp_path / "best.yaml", ["robot=bittle", "grid=none", "controller=skill"])
    with pytest.raises(ConfigError) as err:
        make_plan(load_config(path))
    assert "which the board plays itself: replay it with --as-skill (uploaded with K), or send ktrF" in str(err.value)
    assert "closes its loop" not in str(err.value)


@pytest.mark.parametrize("option", ["cpg_feedback", "cpg_imu"])
def test_closed_loop_gains_are_the_robots_own(option):
    """robot=bittle controller=cpg_feedback took the Laikago's roll-rate gain (half the speed, four times the yaw);
    controller=cpg_imu on the Laikago the Bittle's heading gain. Each robot's gains are in its own file; the keys
    of the combinations that were tuned (Laikago cpg_feedback, Bittle cpg_imu) are as before."""
    from sweep import compose_config
    from sweep.config.identity import cell_key
    from sweep.trial.spec import trial_config

    bittle = compose_config([f"controller={option}", "robot=bittle"]).controller
    laikago = compose_config([f"controller={option}", "robot=laikago"]).controller
    assert (bittle.heading_gain, bittle.roll_rate_gain) == (1.0, 0.0)
    assert (laikago.heading_gain, laikago.roll_rate_gain) == (0.0, 0.15)
    assert bittle.contact_gain == laikago.contact_gain == 0.0
    tuned = {
        "cpg_feedback": ("laikago", "8cd9a37576014703"),
        "cpg_imu": ("bittle", "5102a7a16aacc4be"),
    }  # Bittle: robot.board has its skill keys
    robot, key = tuned[option]
    assert cell_key(trial_config(compose_config([f"controller={option}", f"robot={robot}"]))) == key


def test_a_robot_without_closed_loop_gains_is_refused_naming_the_file(tmp_path):
    import shutil

    from sweep.config.compose import CONF_DIR

    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    shutil.copy(conf / "robot" / "laikago.yaml", conf / "robot" / "mybot.yaml")
    with pytest.raises(ConfigError, match=r"robot=mybot has none .* write conf/controller/feedback/mybot\.yaml"):
        check_overrides(["robot=mybot", "controller=cpg_imu"], conf)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (  # 4 and 8 pass; 5 was refused mid-study, leaving a run every resume refused
            ["+search.space.sim.control_every={low:4,high:8}"],
            r"search\.space\.sim\.control_every \(inside 4\.\.8\) = 5: control period",
        ),
        (  # a "best" cpg.omega_stance of a skill that never read it
            ["robot=bittle", "controller=skill"],
            r"search\.space\.cpg\.omega_stance: controller=skill does not read the cpg group",
        ),
        (  # an error row with a traceback, exit 0: the floor's size needs the robot's body length
            ["perturb.terrain_amplitude_m=0.02", "+search.space.perturb.terrain_feature_m={low:0.001,high:0.002}"],
            r"search\.space\.perturb\.terrain_feature_m\.low = 0\.001: perturb\.terrain_feature_m must be at least",
        ),
        (  # ran trot's coupling under the name gallop
            ["+search.space.gait.name=[gallop,trot]"],
            r"search\.space\.gait\.name\[0\] = 'gallop': search\.space\.gait\.name must be one of bound, pace, trot",
        ),
    ],
)
def test_a_search_space_is_checked_at_every_value_it_can_propose_before_the_study(tmp_path, extra, message):
    from sweep import compose_config
    from sweep.run.search.loop import plan_search

    with pytest.raises(ConfigError, match=message):
        plan_search(compose_config(["search=tpe", *extra]), tmp_path / "run", extra)
    assert not (tmp_path / "run").exists()


def test_a_gait_chosen_by_name_in_a_grid_or_a_search_switches_its_coupling(tmp_path):
    """+search.space.gait.name='[trot,pace]' was refused ("gait.name must match gait.coupling")."""
    from sweep import compose_config
    from sweep.config.identity import cell_key
    from sweep.run.grid import cells
    from sweep.run.search.loop import plan_search
    from sweep.trial.spec import trial_config

    _, by_name = cells(compose_config(["grid=none", "+grid.axes.gait.name=[trot,pace]"]))
    assert [c.key for c in by_name] == [cell_key(trial_config(compose_config(["grid=none", f"gait={g}"])))
                                        for g in ("trot", "pace")]  # fmt: skip
    extra = ["+search.space.gait.name=[trot,pace]"]
    base, settings = plan_search(compose_config(["search=tpe", *extra]), tmp_path / "run", extra)
    assert [p.key for p in settings.params][-1] == "gait.name"
    from sweep.config.compose import gait_coupling
    from sweep.run.search.space import point_config

    assert point_config(base, {"gait.name": "pace"})["gait"]["coupling"] == gait_coupling("pace").tolist()


@pytest.mark.slow
def test_the_stop_hint_is_a_command_that_completes_the_run(tmp_path):
    """SIGTERM printed "complete the run with ... resume=<dir>" without the run's arguments: for a search (or any
    non-default key) that command was refused. The printed command, pasted, completes the study."""
    import shlex

    run = tmp_path / "run"
    args = ["search=random", "search.budget=12", "seeds=1", "trial.duration_s=2", "n_jobs=1", "cpg.gamma=4"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "sweep", *args, "progress=false", f"hydra.run.dir={run}"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_parts(run, 1, timeout_s=300)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-2000:]
    hint = err.split("complete the run with ", 1)[1].strip().splitlines()[0]
    command = shlex.split(hint)
    assert command[1:3] == ["-m", "sweep"] and "search=random" in command and f"resume={run}" in command
    done = subprocess.run([sys.executable, *command[1:]], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert pd.read_parquet(run / "results")["search_trial"].nunique() == 12


@pytest.mark.parametrize(
    "extra",
    [
        ["grid=none", "perturb.terrain_amplitude_m=0.02", "perturb.terrain_feature_m=0.001"],
        ["grid=none", "perturb.terrain_amplitude_m=0.02", "+perturb.randomize.terrain_feature_m=[0.001,0.3]"],
    ],
)
def test_too_fine_a_terrain_is_refused_before_the_first_trial(tmp_path, extra):
    """It was an error row with a traceback and exit 0: the floor's size needs the body length, measured from the
    model, so the plan measures it when it loads each robot."""
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", *extra, "seeds=1", f"hydra.run.dir={tmp_path / 'run'}"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2 and "terrain_feature_m must be at least 0.05" in proc.stderr, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and not (tmp_path / "run").exists()


@pytest.mark.slow
def test_a_search_point_refused_mid_study_is_told_as_failed_and_the_study_goes_on(tmp_path):
    """A float range between whole physics steps: a drawn latency is refused. It stopped the study and left a run
    that every resume refused the same way; now the point is told as failed and the study reaches its budget."""
    run = tmp_path / "run"
    args = ["search=random", "search.budget=3", "seeds=1", "trial.duration_s=0.5", "progress=false"]
    args += ["+search.space.perturb.latency_s={low:0.0,high:0.025}", f"hydra.run.dir={run}"]
    proc = subprocess.run([sys.executable, "-m", "sweep", *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "refused, told as failed (no trial ran)" in proc.stderr and "3 of 3 trials finished" in proc.stdout
    again = subprocess.run([sys.executable, "-m", "sweep", *args, f"resume={run}"], capture_output=True, text=True)
    assert again.returncode == 0 and "3 of 3 trials finished (0 now" in again.stdout, again.stdout + again.stderr


@pytest.mark.parametrize(("arg", "expected"), [("seeds=null", "an integer"), ("trial.duration_s=null", "a number")])
def test_null_on_a_key_that_is_not_optional_is_one_line_naming_the_key_and_exit_2(capsys, arg, expected):
    """Hydra's "field is not Optional" page and exit 1; optional keys still take null."""
    from sweep.cli import precheck

    key = arg.split("=", 1)[0]
    with pytest.raises(ConfigError) as err:
        check_overrides([arg])
    assert str(err.value) == f"{key} must be {expected}, not null (the key is not optional); got {arg!r}"
    with pytest.raises(SystemExit) as stop:
        precheck([arg])
    assert stop.value.code == 2 and capsys.readouterr().err.count("\n") == 1
    check_overrides(["robot=bittle", "robot.board.loop_ms=null", "perturb.push_every_s=null", "resume=null"])


def skill_spec(*extra: str):
    from sweep import compose_config
    from sweep.trial.spec import trial_spec

    return trial_spec(compose_config(["robot=bittle", "grid=none", "robot.delivery=skill", *extra]))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (  # 2 frames for 8 cycles: the board idled 100 s a frame
            ["robot.board.loop_ms=100000"],
            r"robot\.board\.loop_ms must be null \(= 1\) or within 0\.\.5 ms \(opencat\.gait\.BIBOARD_LOOP_RANGE_MS",
        ),
        (
            ["robot.board.name=nyboard", "robot.board.skill_pass_ms=60"],
            r"robot\.board\.skill_pass_ms must be null \(= 2\.5\) or within 1\.\.6 ms \(opencat\.gait\.NYBOARD_PASS",
        ),
        (["robot.board.pass_s=5"], r"robot\.board\.pass_s must be null or within 0\.002\.\.0\.02 s \(opencat\.motion"),
        (  # the host link's share of a dead time cannot be more than the dead time
            ["robot.board.link_latency_s=0.5"],
            r"robot\.board\.link_latency_s must be at most robot\.motor\.latency_s \(0\.02 s\)",
        ),
        (  # 4 frames for 5 cycles: a "cycle" shorter than a frame
            ["cpg.omega_stance=100", "cpg.omega_swing=100"],
            r"one CPG cycle of 0\.009\d* s is 0\.8 frames of the biboard's 12\.0 ms: fewer than 4 frames a cycle",
        ),
    ],
)
def test_absurd_board_timing_and_aliased_tables_are_refused_naming_the_key(extra, message):
    with pytest.raises(ConfigError, match=message):
        skill_spec(*extra)


def test_the_skill_check_of_a_very_slow_cpg_is_refused_at_once():
    """omega 1e-3: the limit cycle was sampled for 12 guessed cycles of 17 minutes each, silent for minutes."""
    import time

    start = time.monotonic()
    with pytest.raises(
        ConfigError,
        match=r"one CPG cycle of about 1\.05e\+03 s .* longer than the biboard's longest table, 125 frames of 12\.0 ms",
    ):
        skill_spec("cpg.omega_stance=1e-3", "cpg.omega_swing=1e-3")
    assert time.monotonic() - start < 5


def test_a_stop_before_any_trial_names_no_folder_that_is_not_there(tmp_path):
    """SIGTERM while the plan was checked said "the finished trials are kept in <dir>" of a dir it then removed."""
    from sweep.cli import stop_message

    gone = tmp_path / "run"
    line = stop_message("terminated (SIGTERM)", gone, ["cpg.gamma=4", f"hydra.run.dir={gone}"])
    assert "before any trial was stored (no run directory is left): run it again with " in line
    assert line.endswith(f"-m sweep cpg.gamma=4 hydra.run.dir={gone}") and "kept in" not in line
    gone.mkdir()
    line = stop_message("terminated (SIGTERM)", gone, ["cpg.gamma=4"])
    assert f"the finished trials are kept in {gone}; complete the run with " in line
    assert line.endswith(f"-m sweep cpg.gamma=4 resume={gone}")


WIDE = ["mapping.hip_range=0.8", "mapping.knee_range=1.2"]


def test_a_skill_table_the_export_refuses_is_refused_by_the_sweep_too(tmp_path, capsys):
    """84 angles clamped by up to 12 deg: the sweep played them with no column saying so, export refused them."""
    from support import resolved_config

    from bittle.cli import main as bittle_main

    rule = r"84 angle\(s\) of the biboard's skill would need clamping to the safe limits, by up to 12 deg \(more than 3"
    with pytest.raises(ConfigError, match=rf"robot\.delivery=skill: {rule}"):
        skill_spec(*WIDE)
    config = resolved_config(tmp_path / "best.yaml", ["robot=bittle", "grid=none", "robot.delivery=skill", *WIDE])
    assert bittle_main(["export", str(config)]) == 2
    err = capsys.readouterr().err
    assert "error: refused: 84 angle(s) of the biboard's skill would need clamping" in err and err.count("\n") == 1
    assert "--allow-clamp" in err
    assert bittle_main(["export", str(config), "--allow-clamp", "-o", str(tmp_path / "wide.h")]) == 0
    assert (tmp_path / "wide.h").is_file()


def test_a_board_played_gait_refuses_a_latency_it_cannot_feel():
    """perturb.latency_s delays the host's commands: a skill the board plays gets none after its start, so the
    condition was bit-identical to nominal and marked met; randomize=bittle's latency draw was dropped alike."""
    from sweep.trial.perturb import NotApplicable

    with pytest.raises(NotApplicable, match=r"perturb\.latency_s delays the host's commands, and a gait the board"):
        skill_spec("perturb.latency_s=0.02")
    with pytest.raises(
        NotApplicable,
        match=r"perturb\.randomize\.latency_s delays .* never applied: take it out with ~perturb\.randomize\.latency_s",
    ):
        skill_spec("randomize=bittle")
    from sweep import compose_config
    from sweep.trial.spec import trial_spec

    trial_spec(compose_config(["robot=bittle", "grid=none", "robot.delivery=stream", "perturb.latency_s=0.02"]))


def test_the_robust_suite_shows_a_condition_that_does_not_apply_as_not_applicable(tmp_path):
    from omegaconf import OmegaConf

    from analysis import robust
    from sweep import compose_config

    skill = compose_config(["robot=bittle", "grid=none", "robot.delivery=skill"])
    suite = robust.load_suite(robust.suite_path("bittle"))
    skipped = robust.not_applicable(OmegaConf.create(OmegaConf.to_container(skill, resolve=True)), suite)
    assert list(skipped) == ["latency_40ms"] and skipped["latency_40ms"].startswith("not applicable: ")
    stream = compose_config(["robot=bittle", "grid=none", "robot.delivery=stream"])
    assert robust.not_applicable(OmegaConf.create(OmegaConf.to_container(stream, resolve=True)), suite) == {}


def test_messages_name_what_the_user_wrote():
    """controller=cpg_imu was called controller=cpg_feedback (the controller its file names)."""
    with pytest.raises(ConfigError, match=r"cannot close controller=cpg_imu's loop"):
        check_overrides(["robot=bittle", "robot.delivery=skill", "controller=cpg_imu"])


def test_the_robust_suite_names_n_jobs_when_it_is_bad(tmp_path, capsys):
    from analysis import robust

    with pytest.raises(SystemExit) as stop:
        robust.main([str(tmp_path), "--n-jobs", "0"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "--n-jobs must be >= 1 or -1 (all cores), got 0" in err and "nominal" not in err


def test_a_table_over_the_int8_period_says_that_limit_not_the_buffer():
    """134 frames, 1077 bytes: the BiBoard's buffer holds 2507; the message gave the bytes and both limits."""
    from opencat.gait import SkillPace
    from sweep.trial.controllers.skill_table import _frames_for

    with pytest.raises(ConfigError) as err:
        _frames_for(1.6, SkillPace("biboard"))
    text = str(err.value)
    assert "over the firmware's 125 frames a gait (its period is an int8)" in text and "2507" not in text
    with pytest.raises(
        ConfigError, match=r"over the board's command buffer of 467 bytes on the nyboard \(at most 57 gait frames\)"
    ):
        _frames_for(1.8, SkillPace("nyboard"))


def test_a_file_that_is_not_a_serial_port_is_called_that():
    from bittle.link import LinkError, PortNotFound, open_port

    with pytest.raises(LinkError) as err:
        open_port("/dev/null")
    assert not isinstance(err.value, PortNotFound)
    assert str(err.value).startswith("/dev/null is not a serial port") and "not found" not in str(err.value)


def test_a_grid_of_board_played_cpg_gaits_says_it_samples_a_table_per_cell():
    from sweep import compose_config
    from sweep.cli import planning_note

    note = planning_note(compose_config(["robot=bittle", "robot.delivery=skill", "grid=bittle"]))
    assert note == (
        "robot.delivery=skill: sampling the CPG's limit cycle into the biboard's skill table for each of the 81 "
        "cells before the first trial"
    )
    assert planning_note(compose_config(["robot=bittle", "robot.delivery=skill", "grid=none"])) == ""
