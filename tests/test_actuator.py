"""The Bittle's actuator: the firmware board between the commands and the servo, the servo's step response, and
the transferability metrics (saturation shares, the board's pace)."""

import math

import numpy as np
import pytest

from opencat.motion import BIBOARD_MOVE as BIBOARD
from opencat.motion import IMMEDIATE, commanded_deg, frame_time_s
from opencat.motion import NYBOARD_MOVE as NYBOARD
from sweep import ConfigError, compose_config, trial_spec
from sweep.config.schema import BoardConfig, MotorConfig
from sweep.step_response import analyse, main, step_response
from sweep.trial.actuator import Actuator, BoardPlant, board_of
from sweep.trial.metrics import actuator_metrics

DEG = math.pi / 180
DT = 0.001


def motor(latency_s: float = 0.0) -> MotorConfig:
    return MotorConfig(
        force_nm=0.25,
        time_constant_s=0.033,
        velocity_gain=1.0,
        max_speed_rad_s=8.7,
        latency_s=latency_s,
        resolution_rad=DEG,
    )


def written(plant: BoardPlant, steps: int, start: int = 0) -> np.ndarray:
    """What the board has written before each physics step, (steps, joints) deg."""
    out = []
    for k in range(start, start + steps):
        plant.due(k)
        out.append(np.degrees(plant.written))
    return np.array(out)


def test_a_biboard_writes_the_eased_passes_of_the_firmware_model_and_blocks_until_the_move_ends():
    plant = BoardPlant(BIBOARD, DT, 2)
    prev, nxt = np.array([30.0, 30.0]), np.array([60.0, 24.0])
    plant.reset(prev * DEG)
    plant.send(0, nxt * DEG, "frame")
    got = written(plant, 200)
    wire_s = 2 * DT  # 18 bytes at 115200 baud = 1.56 ms, whole steps
    t = np.arange(200) * DT - wire_s
    expected = np.where((t >= 0)[:, None], commanded_deg(prev, nxt, np.maximum(t, 0), BIBOARD), prev)
    np.testing.assert_allclose(got, expected, atol=1e-9)  # pass s at read + s * 8 ms, 16 passes for 30 deg
    assert plant.started == [0] and plant.frame_tag == "frame"
    # the next frame waits for the echo: the board is free frame_time_s after the send
    free = round(float(frame_time_s(prev, nxt, BIBOARD)) / DT)
    plant.send(5, prev * DEG, "back")
    written(plant, 200, start=200)
    assert plant.started == [0, free]


def test_a_frame_waiting_for_a_busy_board_is_replaced_by_a_newer_one_and_counted_skipped_unless_a_repeat():
    plant = BoardPlant(BIBOARD, DT, 1)
    plant.reset(np.zeros(1))
    plant.send(0, np.array([40.0]) * DEG, 0)  # 21 passes: about 170 ms
    for k, angle in ((20, 10.0), (40, 12.0), (60, 12.0)):
        plant.send(k, np.array([angle]) * DEG, k)
    written(plant, 400)
    assert plant.skipped == 1  # 10 deg never ran; 12 deg repeated is one frame
    assert len(plant.started) == 2 and plant.frame_tag == 60
    np.testing.assert_allclose(np.degrees(plant.written), [12.0])


def test_an_immediate_board_writes_the_frame_once_it_is_on_the_wire():
    plant = BoardPlant(IMMEDIATE, DT, 1)
    plant.reset(np.zeros(1))
    plant.send(3, np.array([25.0]) * DEG, None)
    got = written(plant, 10)[:, 0]
    assert list(got) == [0.0] * 5 + [25.0] * 5  # 1.6 ms of bytes -> 2 steps


def test_the_actuator_puts_the_board_behind_the_latency_and_a_nyboard_pass_time_can_be_set():
    a = Actuator(motor(latency_s=0.02), DT, 1, BoardConfig(name="biboard", pass_s=None))
    a.reset(np.zeros(1))
    assert a.due(0) is not None
    a.command(np.array([10.0]) * DEG, step=0, tag="c")
    assert all(a.due(k) is None for k in range(1, 22))  # 20 ms latency + 2 ms wire, then 1 ms read
    assert a.due(23) is not None and a.applied_tag == "c"
    assert board_of(BoardConfig(name="nyboard", pass_s=0.012)).pass_s == 0.012
    assert board_of(BoardConfig(name="nyboard", pass_s=None)) == NYBOARD


def test_a_bad_board_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"robot\.board\.name must be one of nyboard, biboard, immediate"):
        trial_spec(compose_config(["robot=bittle", "robot.board.name=uno"]))
    with pytest.raises(ConfigError, match=r"robot\.board\.pass_s must be > 0"):
        trial_spec(compose_config(["robot=bittle", "robot.board.pass_s=0"]))


def test_step_analysis_reads_dead_time_lag_and_peak_slew_off_a_known_curve():
    t = np.arange(0, 0.5, DT)
    dead, tau = 0.020, 0.033
    angle = 30.0 + 30.0 * np.where(t > dead, 1 - np.exp(-(t - dead) / tau), 0.0)
    r = analyse(t, angle, 30.0, 30.0)
    assert r.dead_ms == pytest.approx(dead * 1e3 + tau * 1e3 * -math.log(0.98), abs=1.01)
    assert r.dead_ms + r.t63_ms == pytest.approx((dead + tau) * 1e3, abs=1.01)
    assert r.slew_deg_s == pytest.approx(30 / tau, rel=0.05)


def test_the_servo_alone_has_the_measured_lag_and_dead_time_and_the_stock_board_slows_the_step(capsys):
    assert main(["step", "--robot", "bittle", "--joint", "LF_knee", "--step-deg", "30", "--board", "immediate"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    values = dict(item.split("=") for item in last.split())
    assert list(values) == ["t63_ms", "slew_deg_s", "dead_ms"]
    assert 25 <= float(values["t63_ms"]) <= 45  # bittlejuice: tau ~33 ms on patched firmware
    assert 15 <= float(values["dead_ms"]) <= 30  # bittlejuice: 22 ms command -> joint motion
    stock = step_response("bittle", "LF_knee", 30.0)  # the robot's board: biboard
    assert stock.dead_ms > float(values["dead_ms"]) + 8  # the read delay and pass 0 (re-writes the start)
    assert stock.t63_ms > float(values["t63_ms"]) + 20  # the eased ramp: about 0.13 s for 30 deg
    assert stock.slew_deg_s < float(values["slew_deg_s"])


def test_the_step_command_refuses_a_joint_the_model_does_not_drive(capsys):
    assert main(["step", "--joint", "LF_elbow"]) == 2
    assert "--joint must be a leg joint of bittle, got 'LF_elbow'" in capsys.readouterr().err
    assert main(["step", "--robot", "laikago", "--joint", "FL_hip_motor_2_chassis_joint"]) == 2  # held fixed
    err = capsys.readouterr().err
    assert "--joint must be a leg joint of laikago" in err and "FL_lower_leg_2_upper_leg_joint" in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "nope"], "--robot must be one of bittle, laikago, got 'nope'"),
        (["--step-deg", "1e6"], "--step-deg must end within LF_knee's limits [-80.0, 120.0] deg"),
        (
            ["--robot", "laikago", "--joint", "FL_upper_leg_2_hip_motor_joint", "--step-deg", "1e6"],
            "--step-deg must be within +-90 deg (FL_upper_leg_2_hip_motor_joint has no URDF limits)",
        ),
    ],
)
def test_the_step_command_refuses_a_robot_or_a_step_it_cannot_measure(argv, message, capsys):
    assert main(["step", *argv]) == 2
    assert message in capsys.readouterr().err


def test_a_laikago_knee_steps_in_the_air_and_a_step_that_is_never_reached_is_an_error(capsys):
    """The body is held above the Laikago's feet (2 standing heights): the knee moves and the lag is finite."""
    assert main(["step", "--robot", "laikago", "--joint", "FL_lower_leg_2_upper_leg_joint"]) == 0
    values = dict(item.split("=") for item in capsys.readouterr().out.strip().splitlines()[-1].split())
    assert all(math.isfinite(float(v)) and float(v) > 0 for v in values.values()), values
    assert main(["step", "--robot", "laikago", "--joint", "FL_lower_leg_2_upper_leg_joint", "--step-deg", "1e-9"]) == 1
    assert "did not reach 63 % of the step" in capsys.readouterr().err  # below the solver's resolution: no nan line


def test_saturation_is_the_busiest_joints_share_of_the_run_and_the_pace_counts_new_frames():
    out = actuator_metrics([0, 30, 10], [5, 0, 0], 100, [0, 50, 100], 2, DT)
    assert out["slew_saturation"] == 0.3 and out["torque_saturation"] == 0.05
    assert out["frame_rate_hz"] == pytest.approx(20.0) and out["frames_skipped"] == 2.0
    none = actuator_metrics([0], [0], 100, None, None, DT)
    assert math.isnan(none["frame_rate_hz"]) and math.isnan(none["frames_skipped"])
