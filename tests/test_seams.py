"""The trial loop's seams: the actuator (one owner of how a command reaches a joint), the controller interface,
and the perturbations (an impulse changes the base's velocity by impulse / mass)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import same_row

from sweep import compose_config, run_trial, simulate, trial_spec
from sweep.config.schema import MotorConfig
from sweep.trial.actuator import Actuator, quantize
from sweep.trial.controllers import Sensed, build_controller
from sweep.trial.world import World

DEG = np.pi / 180


def motor(**kw) -> MotorConfig:
    base = dict(force_nm=1.0, time_constant_s=0.01, velocity_gain=1.0, max_speed_rad_s=None, latency_s=0.0)
    return MotorConfig(**{**base, "resolution_rad": 0.0, **kw})


def test_quantisation_rounds_to_whole_degrees_and_zero_resolution_is_exact():
    q = np.array([0.4, 0.6, -1.49, 29.5]) * DEG
    np.testing.assert_allclose(quantize(q, DEG) / DEG, [0, 1, -1, 30])
    assert quantize(q, 0.0) is q


def test_latency_holds_a_command_back_by_whole_physics_steps_with_its_tag():
    a = Actuator(motor(latency_s=0.003, resolution_rad=DEG), dt=0.001, n_joints=2)
    a.reset(np.zeros(2), tag="start")
    assert a.due(0) is not None and a.applied_tag == "start"  # the start is held at once
    a.command(np.array([10.4, -3.6]) * DEG, step=0, tag="cmd")
    assert [a.due(s) is None for s in (0, 1, 2)] == [True, True, True] and a.applied_tag == "start"
    np.testing.assert_allclose(a.due(3) / DEG, [10, -4])  # three steps later, in whole degrees
    assert a.applied_tag == "cmd" and a.due(4) is None


def test_without_latency_a_command_takes_effect_at_the_next_step_and_the_gain_is_dt_over_tau():
    a = Actuator(motor(time_constant_s=0.02), dt=0.005, n_joints=3)
    a.reset(np.zeros(3))
    a.due(0)
    a.command(np.ones(3), step=7, tag=1)
    np.testing.assert_array_equal(a.due(7), np.ones(3))
    assert a.due(8) is None and a.applied_tag == 1
    assert a.position_gains == [0.25] * 3  # the same servo at any dt


def test_the_trial_loop_knows_controllers_and_actuators_only_by_their_interfaces():
    import sweep.trial.episode

    source = Path(sweep.trial.episode.__file__).read_text()
    assert "import cpg" not in source and "from cpg" not in source
    for internal in ("open_loop_cpg", "quantize", "latency", "HopfNetwork"):
        assert internal not in source, internal
    root = Path(sweep.trial.episode.__file__).parents[2]
    grep = subprocess.run(  # the engine itself; its data package (pybullet_data) holds only model files
        ["git", "grep", "-l", "-E", "(import|from) py[b]ullet( |$)", "--", "*.py"],
        capture_output=True,
        text=True,
        cwd=root,
    )
    assert grep.returncode == 0, grep.stderr
    assert grep.stdout.split() and all(path.startswith("sweep/trial/world/") for path in grep.stdout.split())
    out = subprocess.run(
        [sys.executable, "-c", "import sys, cpg; print(sorted(m for m in sys.modules if m.startswith('sweep')))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert out.strip() == "[]"


def test_the_open_loop_cpg_controller_is_reset_by_the_seed_and_senses_only_the_clock():
    spec = trial_spec(compose_config(["grid=none"]))
    a, b = build_controller(spec.controller, spec.robot), build_controller(spec.controller, spec.robot)
    a.reset(3)
    b.reset(3)
    seen = Sensed(0.5, (1.0, 2.0, 0.4), (0.1, 0.0, 0.3), (True,) * 4, (0.0,) * 12)
    np.testing.assert_array_equal(a.targets(seen), b.targets(Sensed.blind(0.5)))
    b.reset(4)
    assert not np.array_equal(a.targets(Sensed.blind(1.0)), b.targets(Sensed.blind(1.0)))
    assert set(a.state()) == {"cpg_x", "cpg_y"}


def test_an_impulse_changes_the_base_velocity_by_impulse_over_mass():
    """A robot in free fall (no contacts), pushed sideways: every link moves with the base (stiff servos)."""
    spec = trial_spec(compose_config(["grid=none", "sim.gravity=0", "robot.spawn_height_m=2.0"]))
    world = World(spec.robot, spec.sim)
    try:
        world.reset()
        world.hold(world.standing_targets())
        world.advance(10)
        v0, b0 = world.com_velocity(), world.base_velocity()[0]
        impulse = np.array([0.0, 5.0, 0.0])  # N*s
        world.push(impulse)
        world.advance(30)
        v1, b1 = world.com_velocity(), world.base_velocity()[0]
    finally:
        world.close()
    expected = impulse[1] / world.mass_kg
    dv = v1 - v0
    assert dv[1] == pytest.approx(expected, rel=0.01), (dv, expected)
    assert abs(dv[0]) < 0.01 * dv[1] and abs(dv[2]) < 0.01 * dv[1]
    assert (b1 - b0)[1] == pytest.approx(expected, rel=0.10)  # the base, on compliant legs, within 10 %


def test_a_push_of_zero_changes_nothing_and_a_push_changes_the_walk():
    walking = ["grid=none", "cpg.omega_stance=3.5", "cpg.omega_swing=3.0", "trial.duration_s=3"]
    base = run_trial(compose_config(walking), 2)
    zero = run_trial(compose_config([*walking, "perturb.push_dv=[0,0,0]", "perturb.push_at_s=1.0"]), 2)
    pushed = run_trial(compose_config([*walking, "perturb.push_dv=[0,0.8,0]", "perturb.push_at_s=1.0"]), 2)
    assert base["status"] == "ok" and same_row(base, zero)
    assert pushed["status"] in ("ok", "fell") and pushed["lateral_m"] > base["lateral_m"] + 0.05


def test_perturbation_keys_are_checked_naming_the_key():
    from sweep import ConfigError

    with pytest.raises(ConfigError, match=r"perturb\.push_dv must be a vector of 3 velocities"):
        trial_spec(compose_config(["grid=none", "perturb.push_dv=[1,2]"]))
    with pytest.raises(ConfigError, match=r"perturb\.push_at_s must be >= 0, got -1\.0"):
        trial_spec(compose_config(["grid=none", "perturb.push_at_s=-1"]))


def test_a_recording_carries_the_controllers_state():
    cfg = compose_config(["grid=none", "trial.duration_s=0.5", "trial.record=true"])
    row, rec = simulate(trial_spec(cfg), 0)
    assert row["status"] == "ok"
    assert rec.state["cpg_y"].shape == (len(rec.t), 4) and np.isfinite(rec.state["cpg_x"]).all()
