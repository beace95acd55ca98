"""controller=cpg_feedback: the paper's CPG with contact, heading and attitude feedback (gains 0 = the paper's)."""

import numpy as np
import pytest
from support import BITTLE, same_row

from sweep import ConfigError, compose_config, run_trial, simulate, trial_spec

WALK = ["grid=none", "cpg.omega_stance=3.5", "cpg.omega_swing=3.0", "trial.duration_s=3"]
OFF = [
    "controller.contact_gain=0",
    "controller.heading_gain=0",
    "controller.attitude_gain=0",
    "controller.roll_rate_gain=0",
    "controller.pitch_rate_gain=0",
]


def test_with_every_gain_at_zero_it_is_the_open_loop_cpg_bit_for_bit():
    open_loop = run_trial(compose_config(WALK), 7)
    closed = run_trial(compose_config([*WALK, "controller=cpg_feedback", *OFF]), 7)
    assert same_row(open_loop, closed)


@pytest.mark.slow
def test_contact_feedback_holds_legs_and_raises_the_laikagos_duty_factor():
    hold = [*OFF, "controller.contact_gain=1", "controller.contact_window=0.3"]  # contact feedback alone
    cfg = compose_config([*WALK, "controller=cpg_feedback", *hold, "trial.record=true"])
    row, rec = simulate(trial_spec(cfg), 7)
    open_loop = run_trial(compose_config(WALK), 7)
    assert row["status"] == open_loop["status"] == "ok"
    held = rec.state["cpg_rate"] < 1
    assert 0.05 < held.mean() < 0.6  # legs do wait, and not for ever
    duty = np.mean([row[f"duty_{leg}"] for leg in ("LF", "RF", "LH", "RH")])
    duty_open = np.mean([open_loop[f"duty_{leg}"] for leg in ("LF", "RF", "LH", "RH")])
    assert duty > duty_open + 0.05


@pytest.mark.slow
def test_the_imu_heading_loop_walks_the_measured_bittle_straight_at_full_speed():
    """Seed 6 of the default cell: the open loop turns by 0.42 rad in 10 s (docs/results/closed-loop.md)."""
    open_loop = run_trial(compose_config(list(BITTLE)), 6)
    closed = run_trial(compose_config([*BITTLE, "controller=cpg_imu"]), 6)
    assert open_loop["status"] == closed["status"] == "ok"
    assert open_loop["yaw_max_rad"] > 0.3
    assert closed["yaw_max_rad"] < 0.1
    assert closed["speed_bls"] >= 0.9 * open_loop["speed_bls"]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            ["robot=bittle", "controller=cpg_feedback", "controller.contact_gain=0.3"],
            r"controller\.contact_gain must be 0 on robot 'bittle'",
        ),
        (["controller=cpg_feedback", "controller.attitude_gain=nan"], r"controller\.attitude_gain must be a finite"),
        (["controller=cpg_feedback", "controller.roll_rate_gain=inf"], r"controller\.roll_rate_gain must be a finite"),
        (["controller=cpg_feedback", "controller.attitude_limit=0"], r"controller\.attitude_limit must be > 0"),
        (["controller=cpg_feedback", "controller.imu_rate_hz=-5"], r"controller\.imu_rate_hz must be > 0"),
        (["controller=cpg_feedback", "controller.imu_noise_rad=-1"], r"controller\.imu_noise_rad must be >= 0"),
        (["controller=cpg_feedback", "controller.contact_gain=2"], r"controller\.contact_gain must be between 0 and 1"),
        (["controller=cpg_feedback", "controller.imu_rate_hz=1000"], r"imu_rate_hz must be at most the control rate"),
        (["controller=cpg_feedback", "controller.heading_limit=0"], r"controller\.heading_limit must be in \(0, 1\]"),
        (["controller=cpg_feedback", "controller.heading_via=tail"], r"controller\.heading_via must be one of knee_"),
    ],
)
def test_bad_feedback_settings_are_refused_naming_the_key(overrides, message):
    with pytest.raises(ConfigError, match=message):
        trial_spec(compose_config(["grid=none", *overrides]))


def test_an_unknown_controller_key_is_caught_before_hydra_with_a_suggestion():
    from sweep.overrides import check_overrides

    with pytest.raises(
        ConfigError, match=r"controller\.heading_gian is not a config key \(did you mean controller\.heading_gain"
    ):
        check_overrides(["controller=cpg_imu", "controller.heading_gian=1"])
    check_overrides(["controller=cpg_imu", "controller.heading_gain=2"])


def test_the_replay_refuses_a_closed_loop_config(config_file):
    from bittle.config_file import load_config
    from bittle.plan import make_plan

    path = config_file([*BITTLE, "controller=cpg_imu"])
    with pytest.raises(
        ConfigError, match=r"controller 'cpg_feedback' closes its loop .* rerun its cell with controller=cpg"
    ):
        make_plan(load_config(path))
