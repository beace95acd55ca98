"""One headless PyBullet trial of the Laikago: standing, falls, walking, determinism, world reuse, bad config."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from support import same_row as same

from sweep import ConfigError, compose_config, simulate, trial_spec
from sweep.trial.world import close_worlds

WALKING = ["cpg.omega_stance=3.5", "cpg.omega_swing=3.0"]  # a cell of the walking region (docs/results/laikago.md)
METRICS = ("distance_m", "lateral_m", "yaw_rad", "roll_rms_rad", "duty_LF", "contact_lag_RH", "energy_j")


def test_standing_with_zero_amplitude_stays_up_at_nominal_height():
    cfg = compose_config(["mapping.hip_range=0", "mapping.knee_range=0", "trial.duration_s=5", "trial.record=true"])
    spec = trial_spec(cfg)
    row, rec = simulate(spec, 0)
    assert row["status"] == "ok" and not row["fell"]
    H = spec.robot.nominal_height_m
    assert np.all(np.abs(rec.pos[:, 2] - H) < 0.02), (rec.pos[:, 2].min(), rec.pos[:, 2].max(), H)
    assert np.all(np.abs(rec.rpy[:, :2]) < 0.05)
    assert abs(row["distance_m"]) < 0.01
    assert row["walked_s"] == pytest.approx(5.0)


def test_body_length_is_measured_from_the_model(trial):
    row = trial("trial.duration_s=0.1")
    assert row["body_length_m"] == pytest.approx(0.585, abs=0.01)  # chassis collision box along x
    assert row["mass_kg"] == pytest.approx(25.57, abs=0.05)


def test_upside_down_spawn_is_a_roll_fall_and_stops_at_once(trial):
    row = trial(f"trial.spawn_rpy=[{math.pi},0,0]")
    assert row["fell"] and row["status"] == "fell"
    assert row["fall_cause"] == "roll"
    assert row["fall_time_s"] == 0.0
    full = round((1.0 + 10.0) / (1 / 240))
    assert row["sim_steps"] < full / 50


def test_tipped_past_gamma_max_is_a_roll_fall(trial):
    row = trial("trial.spawn_rpy=[0.7,0,0]", "sim.fall.roll_max_rad=0.6")
    assert row["fall_cause"] == "roll"
    assert row["sim_steps"] < 100


def test_pitched_forward_past_its_limit_is_a_pitch_fall(trial):
    row = trial("trial.spawn_rpy=[0,0.8,0]")
    assert row["fall_cause"] == "pitch"


def test_a_collapsed_robot_is_a_height_fall(trial):
    # knees folded far past the standing pose: the chassis sinks below 0.6 H before anything tips
    row = trial(
        "mapping.knee_base=-2.6",
        "mapping.hip_base=1.2",
        "mapping.hip_range=0",
        "mapping.knee_range=0",
        "sim.fall.body_contact=false",
    )
    assert row["fell"] and row["fall_cause"] == "height"
    assert row["sim_steps"] < 2640


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_a_trot_from_the_walking_region_walks_forward_with_diagonal_pairs_in_phase(seed, trial):
    row = trial(*WALKING, seed=seed)
    assert row["status"] == "ok", row
    assert row["distance_m"] > 3.0
    assert row["speed_bls"] == pytest.approx(row["distance_m"] / 10.0 / row["body_length_m"])
    for leg in ("LF", "RF", "LH", "RH"):
        assert 0.05 < row[f"duty_{leg}"] < 0.95  # each foot both carries and swings
    # trot: RH lands with LF, RF and LH half a cycle later
    assert min(row["contact_lag_RH"], 1 - row["contact_lag_RH"]) < 0.15
    assert abs(row["contact_lag_RF"] - 0.5) < 0.15
    assert abs(row["contact_lag_LH"] - 0.5) < 0.15
    # one stride per oscillator cycle: coupled period 1.088 x (pi/21 + pi/18) = 0.35 s here
    assert row["stride_hz"] == pytest.approx(1 / 0.353, rel=0.05)
    assert 0 < row["cost_of_transport"] < 5


def test_same_config_and_seed_repeat_bit_for_bit_after_other_trials(trial):
    args = ["trial.duration_s=3", *WALKING]
    first = trial(*args, seed=5)
    trial("trial.duration_s=2", "cpg.omega_stance=2", "cpg.omega_swing=4.5", seed=9)  # a different predecessor
    trial("trial.duration_s=1", "mapping.knee_range=0.3", seed=1)
    again = trial(*args, seed=5)
    assert same(first, again)


def test_a_reused_world_equals_a_fresh_world(trial):
    args = ["trial.duration_s=3", *WALKING]
    close_worlds()
    fresh = trial(*args, seed=3)
    close_worlds()
    trial("trial.duration_s=2", "gait=bound", seed=4)  # leaves the world in another state
    reused = trial(*args, seed=3)
    assert same(fresh, reused)
    assert fresh["distance_m"] != 0


def test_same_config_and_seed_repeat_in_a_fresh_process(trial):
    args = ["trial.duration_s=3", *WALKING]
    here = trial(*args, seed=11)
    code = (
        "import json, sys; from sweep import compose_config, run_trial; "
        f"r = run_trial(compose_config({args!r}), 11); "
        f"print(json.dumps({{k: r[k] for k in {list(METRICS)!r}}}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    there = json.loads(out.strip().splitlines()[-1])
    assert here["status"] == "ok"
    assert all(here[k] == there[k] or (math.isnan(here[k]) and math.isnan(there[k])) for k in METRICS)


def test_the_seed_changes_the_initial_state_and_so_the_result_nothing_else(trial):
    args = ["trial.duration_s=2", *WALKING]
    a, b = trial(*args, seed=1), trial(*args, seed=2)
    assert a["distance_m"] != b["distance_m"]
    assert a["body_length_m"] == b["body_length_m"] and a["sim_steps"] == b["sim_steps"]
    # with zero amplitude the initial state has nothing to move: different seeds, identical standing
    still = ["trial.duration_s=1", "mapping.hip_range=0", "mapping.knee_range=0"]
    assert same(trial(*still, seed=1), trial(*still, seed=2))


def test_non_finite_state_is_an_error_row_not_a_number(trial):
    row = trial("trial.duration_s=1", "trial.fault=nan")
    assert row["status"] == "error"
    assert "non-finite" in row["error"]


def test_an_exception_inside_a_trial_is_an_error_row(trial):
    row = trial("trial.duration_s=1", "trial.fault=raise")
    assert row["status"] == "error" and "fault injected" in row["error"]


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "robot.legs.LF.hip=FL_thigh_joint",
            r"robot\.legs\.LF\.hip must name a joint of laikago_toes_zup\.urdf, got 'FL_thigh_joint'",
        ),
        (
            "robot.urdf=laikago/missing.urdf",
            r"robot\.urdf must name an existing URDF file, got 'laikago/missing\.urdf'",
        ),
        ("robot.body_links=[belly]", r"robot\.body_links must name a link of .*, got 'belly'"),
        ("sim.dt=0.003", r"control period .* = 0\.012 s is not a whole number of cpg\.dt = 0\.00333"),
        ("cpg.dt=0.007", r"is not a whole number of cpg\.dt = 0\.007 s"),
        ("cpg.omega_swing=-2", r"cpg\.omega_swing must be > 0, got -2\.0"),
        ("trial.duration_s=-1", r"trial\.duration_s must be > 0, got -1\.0"),
        ("sim.fall.h_min_frac=1.5", r"sim\.fall\.h_min_frac must be between 0 and 1"),
    ],
)
def test_bad_config_fails_before_stepping_naming_key_and_value(override, message, trial):
    with pytest.raises(ConfigError, match=message):
        trial(override)


def test_show_without_a_display_says_it_needs_one(monkeypatch, capsys):
    from sweep import show

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(show.sys, "platform", "linux")
    assert show.main(["cpg.omega_stance=4"]) == 2
    err = capsys.readouterr().err
    assert "needs a display" in err and "make video" in err


def test_touchdowns_need_a_real_lift_off_before_they_count():
    from sweep.trial.metrics import touchdowns

    t = np.arange(12) * 0.1
    contact = np.array([0, 0, 1, 1, 0, 1, 1, 0, 0, 0, 1, 1], dtype=bool)  # a one-sample chatter at index 4
    np.testing.assert_allclose(touchdowns(contact, t, min_air=2), [0.2, 1.0])
    np.testing.assert_allclose(touchdowns(contact, t, min_air=1), [0.2, 0.5, 1.0])
    assert touchdowns(np.zeros(5, dtype=bool), t[:5]).size == 0
    assert touchdowns(np.ones(5, dtype=bool), t[:5]).size == 0  # on the ground throughout: no landing


def test_joint_work_is_summed_over_every_physics_step():
    """Energy is sum |tau * omega| dt after each step, not one reading per control step."""
    from sweep.trial.world import World, pb

    spec = trial_spec(compose_config(["robot=bittle"]))
    world = World(spec.robot, spec.sim)
    big_move = np.concatenate((np.full(4, 0.9), np.full(4, -0.3)))  # the servos work
    try:
        world.reset()
        world.hold(big_move)
        work, angles = world.advance(20)
        world.reset()
        world.hold(big_move)
        by_hand, _ = world.advance(1)  # the first step hands the target to the servos
        for _ in range(19):
            pb.stepSimulation(physicsClientId=world.client)
            st = pb.getJointStates(world.body, world.driven, physicsClientId=world.client)
            by_hand += sum(abs(s[1] * s[3]) for s in st) * spec.sim.dt
        assert work == pytest.approx(by_hand, rel=1e-12) and work > 0
        assert angles == pytest.approx([s[0] for s in st])
        last_only = sum(abs(s[1] * s[3]) for s in st) * spec.sim.dt * 20  # what one reading would give
        assert abs(last_only - work) > 0.1 * work  # sampling once per command is visibly wrong here
    finally:
        world.close()


def test_heading_change_is_unwrapped_past_half_a_turn():
    from sweep.trial.metrics import Episode, episode_metrics

    n = 200
    t = np.arange(1, n + 1) * 0.05
    true_yaw = np.linspace(0, 6.4, n)  # more than a full turn
    wrapped = np.arctan2(np.sin(true_yaw), np.cos(true_yaw))
    ep = Episode(
        t=t,
        pos=np.zeros((n, 3)),
        rpy=np.column_stack([np.zeros(n), np.zeros(n), wrapped]),
        feet=np.ones((n, 4), dtype=bool),
        stance_signal=np.zeros((n, 4)),
        start_pos=np.zeros(3),
        start_yaw=0.0,
        energy_j=0.0,
    )
    m = episode_metrics(ep, 0.4, 0.5, 10.0, 9.81, skip_s=1.0)
    assert m["yaw_rad"] == pytest.approx(6.4)
    assert m["yaw_max_rad"] == pytest.approx(6.4)


def test_command_latency_delays_the_joints_by_that_much():
    def lag_samples(latency):
        cfg = compose_config(
            ["robot=bittle", f"robot.motor.latency_s={latency}", "robot.board.link_latency_s=0"]
            + ["trial.duration_s=4", "trial.record=true"]
        )
        _, rec = simulate(trial_spec(cfg), 0)
        cmd = rec.targets[50:, 0] - rec.targets[50:, 0].mean()
        got = rec.angles[50:, 0] - rec.angles[50:, 0].mean()
        corr = [float(np.dot(cmd[: len(cmd) - k], got[k:])) for k in range(10)]
        return int(np.argmax(corr))

    assert lag_samples(0.06) - lag_samples(0.0) == 3  # 60 ms = three 50 Hz control steps


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("gait.name=walk", r"gait\.name must match gait\.coupling: 'walk' names conf/gait/walk\.yaml"),
        ("trial.duration_s=0.001", r"trial\.duration_s = 0\.001 s is not a whole number of control period"),
        ("trial.settle_s=0.255", r"trial\.settle_s = 0\.255 s is not a whole number of control period"),
        ("robot.legs.LF.hip_offset=nan", r"robot\.legs\.LF\.hip_offset must be a finite number, got nan"),
        ("robot.standing_pose.knee=inf", r"robot\.standing_pose\.knee must be a finite number, got inf"),
    ],
)
def test_more_bad_values_fail_before_stepping(override, message, trial):
    with pytest.raises(ConfigError, match=message):
        trial("grid=none", override)
