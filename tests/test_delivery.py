"""robot.delivery: the CPG gait delivered to the Bittle's board as a skill it plays (its limit cycle sampled into a
table at the board's pace) or streamed; bad input refused before any trial."""

import subprocess
import sys

import numpy as np
import pytest

from sweep import ConfigError, compose_config, simulate, trial_spec
from sweep.trial.joint_map import FirmwareMap

BITTLE = ["robot=bittle"]


def spec_of(*overrides: str):
    return trial_spec(compose_config([*BITTLE, *overrides]))


@pytest.mark.parametrize("board", ["biboard", "nyboard"])
def test_the_cpg_as_a_skill_is_its_limit_cycle_at_the_boards_pace(board):
    spec = spec_of("robot.delivery=skill", f"robot.board.name={board}")
    sk = spec.onboard
    assert spec.delivery == "skill" and sk.name == "cpg"
    h = spec.controller.spec.hopf  # the half-cycles at omega_stance and omega_swing (x omega_scale rad/s)
    assert sk.source_period_s == pytest.approx(
        np.pi / (h.omega_stance * h.omega_scale) + np.pi / (h.omega_swing * h.omega_scale), rel=0.1
    )
    assert sk.gait_cycle_s == pytest.approx(sk.source_period_s, rel=0.02)  # whole cycles, frames at the pace
    assert sk.array[:4] == [sk.period, 0, 0, 1] and len(sk.array) == 4 + 8 * sk.period
    fw = FirmwareMap.of(spec.robot.firmware)
    assert (sk.frames_deg >= fw.lower_deg[8:]).all() and (sk.frames_deg <= fw.upper_deg[8:]).all()
    # the table's frames are the stream's: the same CPG converted the replay's way, so each joint's range over a
    # cycle is the streamed frames' range (the stream samples at 50 Hz after its ramp, the table at the pace)
    stream = spec_of(f"robot.board.name={board}")
    assert stream.delivery == "stream" and stream.onboard is None
    from bittle.plan import frames, make_plan
    from sweep.trial.spec import trial_config

    plan = make_plan(trial_config(compose_config(BITTLE)), 50.0, 8.0)
    late = np.array([f.angles[8:16] for f in frames(plan) if f.t_s >= 4.0])
    np.testing.assert_allclose(sk.frames_deg.min(axis=0), late.min(axis=0), atol=2)
    np.testing.assert_allclose(sk.frames_deg.max(axis=0), late.max(axis=0), atol=2)


def test_a_skill_delivered_trial_plays_every_frame_at_the_boards_pace():
    spec = spec_of("robot.delivery=skill", "trial.duration_s=3")
    row, rec = simulate(spec, 3, record=True)
    assert row["status"] == "ok", row["error"] or row["fall_cause"]
    assert row["frames_skipped"] == 0 and row["frame_rate_hz"] == pytest.approx(1000 / 12, rel=0.01)
    assert row["distance_m"] > 0
    # what the servos were given is the table (joints 8-15 -> the model's legs), nothing in between
    fw = FirmwareMap.of(spec.robot.firmware)
    played = np.rint(fw.gait_degrees(rec.targets[len(rec.t) // 2 :])).astype(int)
    table = {tuple(row) for row in spec.onboard.frames_deg.tolist()}
    assert {tuple(r) for r in played.tolist()} <= table


def test_bad_deliveries_and_board_timings_are_refused_naming_the_key():
    cases = [
        (["robot.delivery=wireless"], r"robot\.delivery must be one of stream, skill or null, got 'wireless'"),
        (["robot.delivery=skill", "robot.board.name=immediate"], r"robot\.board\.name must be one of biboard, nyboard"),
        (["robot.delivery=skill", "controller=cpg_feedback"], r"plays a fixed table on the board, which cannot close"),
        (["robot.board.run_delay_ms=25"], r"robot\.board\.run_delay_ms must be a whole number of ms within 0\.\.20"),
        (["robot.board.loop_ms=-1"], r"robot\.board\.loop_ms must be null \(= 1\) or a finite number of ms >= 0"),
        (["robot.board.skill_pass_ms=nan"], r"robot\.board\.skill_pass_ms must be a finite number, got nan"),
        (["robot.board.skill_pass_ms=0"], r"robot\.board\.skill_pass_ms must be > 0 ms"),
        (["robot.board.run_delay_ms=7.5"], r"robot\.board\.run_delay_ms must be a whole number of ms within 0\.\.20"),
        (["robot.board.link_latency_s=-1"], r"robot\.board\.link_latency_s must be a finite number of s >= 0"),
        (  # a CPG too slow for the NyBoard's buffer: one cycle of 1.8 s is 59 frames of 30 ms
            ["robot.delivery=skill", "robot.board.name=nyboard", "cpg.omega_scale=1", "cpg.gamma=0.5"],
            r"one CPG cycle of 1\.\d+ s is \d+ frames .* over the board's command buffer of 467 bytes .* \(at most 57",
        ),
        (["controller=skill", "controller.skill=balance"], r"no skill 'balance'"),
    ]
    for overrides, message in cases:
        with pytest.raises(ConfigError, match=message):
            spec_of(*overrides)
    with pytest.raises(ConfigError, match=r"robot\.delivery=skill needs a robot with an OpenCat board"):
        trial_spec(compose_config(["robot=laikago", "robot.delivery=skill"]))


@pytest.mark.slow
def test_a_table_over_the_buffer_exits_2_before_any_trial_and_leaves_no_run(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "sweep",
            *BITTLE,
            "robot.delivery=skill",
            "robot.board.name=nyboard",
            "cpg.omega_scale=1",
            "cpg.gamma=0.5",
            "grid=none",
            "seeds=1",
            f"hydra.run.dir={tmp_path / 'run'}",
            "progress=false",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 2, out.stderr[-1500:]
    assert "command buffer of 467 bytes" in out.stderr and len(out.stderr.strip().splitlines()) <= 2
    assert not (tmp_path / "run").exists()  # no run folder


def test_a_gait_delivered_another_way_starts_from_the_same_seed_and_a_stream_keeps_its_harness_4_seed():
    from sweep.config.identity import cell_key, trial_seed
    from sweep.trial.spec import trial_config

    stream = trial_config(compose_config(BITTLE))
    skill = trial_config(compose_config([*BITTLE, "robot.delivery=skill", "robot.board.balance=true"]))
    assert cell_key(stream) != cell_key(skill)  # another trial ...
    assert trial_seed(stream, 0) == trial_seed(skill, 0)  # ... from the same draw (common random numbers)
    assert trial_seed(stream, 0) == 1338014922  # the seed at harness 4 (bfd5927): streamed figures stand


def test_the_table_holds_the_whole_number_of_cycles_closest_to_the_cpgs_period_within_the_buffer():
    from opencat.gait import SkillPace
    from sweep.trial.controllers.skill_table import _frames_for

    bi, ny = SkillPace("biboard"), SkillPace("nyboard")
    assert _frames_for(0.3, bi) == (1, 25)  # 25 frames of 12 ms are 0.300 s exactly: one cycle (ties: fewer)
    cycles, n = _frames_for(0.307, bi)  # 25.6 frames a cycle: 2 cycles (51 frames, 0.2 % off) beat 1 (26, 1.6 %)
    assert (cycles, n) == (2, 51)
    cycles, n = _frames_for(0.307, ny)  # 30 ms frames: the best whole number within 57 frames
    assert n <= 57 and abs(n * 0.030 - cycles * 0.307) / (cycles * 0.307) < 0.01
    assert _frames_for(0.307, bi, max_cycles=1) == (1, 26)  # no more cycles than were sampled


def test_the_boards_balance_corrections_level_the_model(tmp_path):
    """opencat.imu.imu_deg's convention (pitch > 0 nose up, roll > 0 left up) makes the firmware's corrections restoring
    on the model: the correction for a nose-up reading pitches it nose down, for a left-up reading rolls it left
    down."""
    from opencat.balance import BIBOARD_BALANCE, adjust, deviation
    from sweep.trial.world import get_world

    spec = spec_of()
    world = get_world(spec.robot, spec.sim)
    fw = FirmwareMap.of(spec.robot.firmware)

    def imu_after(deg8):
        world.reset((0.0, 0.0, 0.0))
        world.hold(fw.gait_model_rad(deg8))
        world.advance(1500)
        return world.imu_deg()

    level = imu_after(np.full(8, 30.0))
    for reading, axis in (((0.0, 10.0), 1), ((10.0, 0.0), 0)):
        corr = np.array([adjust(BIBOARD_BALANCE, j, deviation(reading, (0, 0)), 0.0) for j in range(8, 16)])
        after = imu_after(np.full(8, 30.0) + 3 * corr)
        assert after[axis] < level[axis] - 1.0  # the high side came down
