"""From the robot back to the model: the replay's record, its refusals, and the calibration recovering a hidden model
from the virtual Bittle's records (bittle/record.py, bittle/calibrate.py)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from support import BITTLE, FAST_LINK, resolved_config
from virtual_support import open_client, query, virtual

from bittle import cli
from bittle.calibrate import simulated, start_seed, trial_config
from bittle.gait_signal import features, residual_terms
from bittle.observation import gait_start_s, observe, track_speed
from bittle.record import Recorder, read_record, write_measured
from opencat.gait import SkillPlayer
from opencat.imu import biboard_line, imu_sample, nyboard_line, parse_imu_line
from sweep.trial.controllers.on_board import OnBoard
from sweep.trial.spec import trial_spec

HIDDEN = {
    "robot.motor.max_speed_rad_s": math.radians(180.0),
    "robot.foot_friction": 0.35 / 0.44,  # contact friction 0.35 on the 0.44 floor
    "robot.motor.latency_s": 0.030,
}
"""The virtual robot's model, unknown to the calibration: slew 180 deg/s, friction 0.35, dead time 30 ms."""
FIT_GAITS = {
    "cpg_skill": [*BITTLE, "robot.delivery=skill"],
    "crawl_skill": [*BITTLE, "controller=skill", "controller.skill=crF"],
    "back_skill": [*BITTLE, "controller=skill", "controller.skill=bk"],
}
"""Three skills the board plays (a stream's frame rate is the loaded host's, which the simulation does not model):
the CPG trot at 3.3 Hz, Petoi's crawl at 0.8 Hz and its walk backwards at 1.9 Hz."""
HELD_OUT = {"trot_skill": [*BITTLE, "controller=skill", "controller.skill=trF"]}
GAIT_S = 6.0
"""s of each replay: a few seconds keep the real-time virtual Bittle's part short."""
TRIALS = 80
VIRTUAL_SEED = 3
"""The first virtual Bittle's seed (one more for each gait): kbalance shifts other than the simulation's seed 0's."""


# ---------------------------------------------------------------------------------------------- quick: the files
def test_a_record_written_reads_back_with_its_tables(tmp_path):
    rec = Recorder(tmp_path / "r", meta={"delivery": "skill", "gait": "trot", "duration_s": 3.0, "config": "x"})
    rec.t0 = 100.0
    rec.command(b"kbalance\n", now=100.5)
    rec.line("k", now=100.6)  # before the handshake named the board: an echo
    rec.board = "biboard"
    rec.command(b"K\x03\x00~", now=101.0)
    rec.line(biboard_line((0.1, -0.2, 9.8), (12.5, -3.25, 4.0)), now=101.02)
    rec.line("K", now=101.1)
    path = rec.write()
    write_measured(path, walked_m=0.42, surface="fabric mat")
    r = read_record(path)
    assert r.board == "biboard" and r.delivery == "skill" and r.imu_available and r.walked_m == 0.42
    assert list(r.commands["token"]) == ["k", "K"] and r.commands["bytes"].tolist() == [9, 4]
    assert r.motion_start_s == pytest.approx(1.0)  # the K upload, not the kbalance posture
    assert list(r.echoes["text"]) == ["k", "K"]
    s = r.imu.iloc[0]
    assert (s["ax"], s["yaw_deg"], s["pitch_deg"], s["roll_deg"]) == pytest.approx((0.1, 12.5, -3.2, 4.0), abs=0.06)
    assert r.measured["surface"] == "fabric mat"
    assert pd.read_csv(path / "imu.csv").columns.tolist() == [
        "t_s",
        "ax",
        "ay",
        "az",
        "yaw_deg",
        "pitch_deg",
        "roll_deg",
    ]


def test_nyboard_lines_have_no_yaw_and_other_lines_are_echoes(tmp_path):
    rec = Recorder(tmp_path / "n", meta={"delivery": "stream", "duration_s": 1.0})
    rec.board = "nyboard"
    rec.line(nyboard_line(1.5, -2.25), now=rec.t0 + 0.1)
    rec.line("L", now=rec.t0 + 0.2)
    rec.line("Ready!", now=rec.t0 + 0.3)
    r = read_record(rec.write())
    assert len(r.imu) == 1 and math.isnan(r.imu["yaw_deg"].iloc[0]) and r.imu["roll_deg"].iloc[0] == -2.25
    assert list(r.echoes["text"]) == ["L", "Ready!"]


def test_a_record_without_imu_lines_says_so(tmp_path):
    rec = Recorder(tmp_path / "e", meta={"delivery": "skill", "duration_s": 1.0})
    rec.board = "biboard"
    r = read_record(rec.write())
    assert not r.imu_available and r.meta["imu_reason"]


def test_the_virtual_line_is_the_firmware_convention():
    line = imu_sample("biboard", math.radians(5), math.radians(10), math.radians(-20), (0.5, 0.0, -1.0))
    got = parse_imu_line(line, "biboard")
    assert got.roll_deg == 5.0 and got.pitch_deg == -10.0 and got.yaw_deg == -20.0  # nose up is pitch > 0 negated
    ny = parse_imu_line(imu_sample("nyboard", 0.1, 0.0, 1.0), "nyboard")
    assert ny.yaw_deg is None and ny.roll_deg == pytest.approx(math.degrees(0.1), abs=1e-5)


def test_features_find_the_line_and_its_amplitude():
    t = np.arange(1.0, 6.0, 0.02)
    pitch = 3.0 * np.sin(2 * np.pi * 2.5 * t) + 0.5
    roll = 1.0 * np.cos(2 * np.pi * 2.5 * t)
    f = features(t, pitch, roll, None, 0.1)
    assert f.cadence_hz == pytest.approx(2.5, rel=0.01) and abs(f.pitch) == pytest.approx(3.0, rel=0.02)
    assert abs(f.roll) == pytest.approx(1.0, rel=0.02)
    same = residual_terms(f, f)
    assert all(abs(v) < 1e-9 for v in same.values()) and "speed" in same


# ---------------------------------------------------------------------------------------------- quick: refusals
def _record(
    tmp_path: Path,
    name: str,
    board: str = "biboard",
    firmware: str = "B10_250712",
    imu: bool = True,
    swing: float = 1.0,
    overrides: tuple[str, ...] = (),
) -> Path:
    config = resolved_config(tmp_path / f"{name}.yaml", [*BITTLE, "robot.delivery=skill", *overrides])
    rec = Recorder(
        tmp_path / name,
        meta={"delivery": "skill", "gait": "trot", "duration_s": 5.0, "config": str(config), "firmware": firmware},
    )
    rec.board = board
    rec.t0 = 0.0
    rec.command(b"K\x03~", now=1.0)
    for t in np.arange(1.0, 6.0, 0.02) if imu else []:
        rec.line(imu_sample(board, swing * 0.05 * math.sin(15 * t), swing * 0.02 * math.cos(15 * t), 0.0), now=float(t))
    rec.command(b"d\n", now=6.0)
    rec.meta.update(board=board)
    return rec.write()


def _calibrate(*argv: str) -> int:
    return cli.main(["calibrate", *argv])


def test_calibrate_refuses_a_record_without_imu(tmp_path, capsys):
    out = tmp_path / "cal.yaml"
    assert _calibrate(str(_record(tmp_path, "a", imu=False)), "-o", str(out)) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has no IMU samples" in err[0] and not out.exists()


def test_calibrate_refuses_a_record_whose_body_did_not_walk(tmp_path, capsys):
    out = tmp_path / "cal.yaml"
    assert _calibrate(str(_record(tmp_path, "still", swing=0.0)), "-o", str(out)) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did not walk while the board printed" in err[0] and not out.exists()


def test_calibrate_refuses_records_of_two_boards(tmp_path, capsys):
    a, b = _record(tmp_path, "a"), _record(tmp_path, "b", board="nyboard", firmware="N_250224")
    out = tmp_path / "cal.yaml"
    assert _calibrate(str(a), str(b), "-o", str(out)) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "one board and firmware" in err[0] and not out.exists()


def test_calibrate_refuses_a_track_that_misses_the_record(tmp_path, capsys):
    track = tmp_path / "track.csv"
    pd.DataFrame(
        {"t_s": [50.0, 51.0, 52.0], "x_m": [0, 0.1, 0.2], "y_m": [0, 0, 0], "heading_rad": 0, "visible": True}
    ).to_csv(track, index=False)
    out = tmp_path / "cal.yaml"
    assert _calibrate(str(_record(tmp_path, "a")), "--track", str(track), "-o", str(out)) == cli.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not overlap" in err[0] and not out.exists()


def test_track_speed_over_the_window():
    t = np.arange(0, 10, 0.1)
    track = pd.DataFrame({"t_s": t, "x_m": 0.05 * t, "y_m": 0.0, "heading_rad": 0.0, "visible": t % 1 > 0.2})
    assert track_speed(track, 2.0, 8.0, Path("t")) == pytest.approx(0.05, rel=1e-6)


def test_replay_refuses_a_record_dir_that_holds_one(tmp_path, capsys, bittle_config_file):
    old = _record(tmp_path, "old")
    code = cli.main(["replay", str(bittle_config_file), "--port", "/dev/null", "--record", str(old)])
    assert code == cli.EXIT_USAGE and "holds a record already" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- quick: the gait's start
def _echoed_record(tmp_path: Path, name: str, into_s: float | None) -> Path:
    """A record of the CPG skill whose board echoed the upload ``into_s`` after it was on the board (None: no echo)."""
    path = _record(tmp_path, name)
    if into_s is not None:
        rec = read_record(path)
        start = gait_start_s(rec)
        echoes = pd.concat([rec.echoes, pd.DataFrame({"t_s": [start + into_s], "text": ["K"]})])
        echoes.sort_values("t_s").to_csv(path / "echoes.csv", index=False)
    return path


def test_the_simulation_starts_the_gait_from_the_posture_the_board_moved_from(tmp_path):
    """The firmware shifts kbalance by a random whole degree (-3..+2 on a BiBoard), and the move into the gait takes
    one 4 ms pass a degree: the record's echo says which shift the board drew, and the simulation starts there."""
    obs = observe(_record(tmp_path, "probe"))
    spec = trial_spec(trial_config(obs, {}))
    board = OnBoard(spec.onboard, spec.robot)
    frames = board.play().frames_deg
    for shift in (-3, 0, 2):
        start = np.full(8, 30.0 + shift)
        into = SkillPlayer(frames, board.skill.pace, start, board.skill.expected_rp).transform_s
        for late_s in (0.0003, 0.003):  # the echo's line on the wire and the host's read come after the move
            seed = start_seed(observe(_echoed_record(tmp_path, f"s{shift}_{late_s}", into + late_s)))
            board.reset(seed)
            assert not board.mirrored  # a K upload plays the table as sent
            got = np.rint(board.play().to_firmware(board.targets(None)))
            assert got.tolist() == start.tolist(), (shift, late_s, seed, got)
    assert start_seed(observe(_echoed_record(tmp_path, "none", None))) == 0  # no echo: the trial's own seed


def test_a_shipped_table_uploaded_with_k_is_never_simulated_mirrored_even_without_an_echo(tmp_path):
    """A NyBoard's k<name> mirrors Petoi's tables at random (seed 0 mirrors trF), but the replay uploads them with
    K, which plays the table as sent: the calibration's simulation of such a record must not mirror it."""
    trf = ("controller=skill", "controller.skill=trF")
    obs = observe(_record(tmp_path, "trf", board="nyboard", firmware="N_250224", overrides=trf))
    assert obs.into_s is None  # no echo in this record
    spec = trial_spec(trial_config(obs, {}))
    board = OnBoard(spec.onboard, spec.robot)
    board.reset(0)
    assert board.mirrored  # the case: the trial's own seed would mirror it
    board.reset(start_seed(obs))
    assert not board.mirrored


# ---------------------------------------------------------------------------------------------- slow: a hidden model
def _replay_recorded(port: str, config: Path, record: Path, skill: bool) -> dict:
    """Replay ``config`` for GAIT_S with a record; then the virtual robot's own walk (its report), which the record's
    measured.yaml gets as a tape would measure it (the straight line from start to end)."""
    argv = ["replay", str(config), "--port", port, "--duration", str(GAIT_S), "--record", str(record)]
    argv += ["--as-skill"] if skill else ["--stream"]
    assert cli.main(argv, timing=FAST_LINK) == 0
    client = open_client(port)
    try:  # the physics may lag the board's clock: wait until it has run the rest that ended the walk
        deadline = time.monotonic() + 60
        while (robot := query(client)["robot"])["commands_pending"] or not robot["resting"]:
            assert time.monotonic() < deadline, "the virtual robot's physics did not catch up"
            time.sleep(0.2)
        walk = robot["walks"][-1]
    finally:
        client.close()
    write_measured(record, walked_m=math.hypot(walk["distance_m"], walk["lateral_m"]), surface="virtual floor")
    return walk


@pytest.mark.slow
@pytest.mark.skipif(
    not os.environ.get("CALIBRATION_TEST"),
    reason="minutes of replays and fitting, past make test-all's budget: make test-calibration runs it (as .ci/run "
    "does), or CALIBRATION_TEST=1",
)
@pytest.mark.timeout(900)  # four real-time replays, then the fit's simulations on every core
def test_calibration_recovers_a_hidden_model(tmp_path):
    t_start = time.perf_counter()
    overrides = [f"{k}={v}" for k, v in HIDDEN.items()]
    records, walks, lag_s = {}, {}, 0.0
    for i, (name, ov) in enumerate({**FIT_GAITS, **HELD_OUT}.items()):
        (tmp_path / name).mkdir()
        config = resolved_config(tmp_path / name / "best.yaml", ov)
        records[name] = tmp_path / name / "record"
        # each gait from heading 0, standing, as a trial spawns it (the simulated floor's friction is not the same
        # at every heading); the board's own seed, so that its kbalance shift is not the simulation's seed 0's
        with virtual(tmp_path / name, "--start", "balance", "--seed", str(VIRTUAL_SEED + i), *overrides) as v:
            walks[name] = _replay_recorded(v.port, config, records[name], skill="stream" not in name)
            lag_s = max(lag_s, v.stop()["time"]["max_physics_lag_s"])
    assert lag_s < 0.2, (
        f"the virtual Bittle's physics fell {lag_s:.2f} s behind its board: its records are not its walk"
    )
    out = tmp_path / "calibration.yaml"
    t0 = time.perf_counter()
    fit = [str(records[n]) for n in FIT_GAITS]
    assert cli.main(["calibrate", *fit, "-o", str(out), "--trials", str(TRIALS)]) == 0
    wall = time.perf_counter() - t0
    cal = yaml.safe_load(out.read_text())
    got = {k: p["value"] for k, p in cal["parameters"].items()}
    held = observe(records["trot_skill"])
    predicted, _ = simulated(held, got)
    walked = held.features.speed_m_s
    figures = {
        "hidden": HIDDEN,
        "fitted": got,
        "uncertainty": {k: p["uncertainty"] for k, p in cal["parameters"].items()},
        "not_pinned_down": cal["not_pinned_down"],
        "residual": cal["residual"],
        "search_residual": cal["search_residual"],
        "start_residual": cal["start_residual"],
        "evaluations": cal["evaluations"],
        "evaluation_wall_s": wall / cal["evaluations"],
        "replays_wall_s": t0 - t_start,
        "held_out_walked_m_s": walked,
        "held_out_predicted_m_s": predicted.speed_m_s,
        "calibration_wall_s": wall,
        "walks": walks,
    }
    print("\n" + json.dumps(figures, indent=1, default=float))
    if os.environ.get("CALIBRATION_FIGURES"):
        Path(os.environ["CALIBRATION_FIGURES"]).write_text(json.dumps(figures, indent=1, default=float))
    slew = got["robot.motor.max_speed_rad_s"]
    assert abs(slew / HIDDEN["robot.motor.max_speed_rad_s"] - 1) <= 0.15, slew
    mu, hidden_mu = got["robot.foot_friction"], HIDDEN["robot.foot_friction"]
    assert abs(mu / hidden_mu - 1) <= 0.20, mu
    assert abs(got["robot.motor.latency_s"] - HIDDEN["robot.motor.latency_s"]) <= 0.005, got["robot.motor.latency_s"]
    assert abs(predicted.speed_m_s / walked - 1) <= 0.10, (predicted.speed_m_s, walked)
    assert "robot.motor.force_nm" in cal["not_pinned_down"]  # the torque limit does not bind in these gaits


# ---------------------------------------------------------------------------------------------- quick: a sweep takes it
def _calibration_file(tmp_path: Path, robot: str = "bittle", value: float = 3.2) -> Path:
    path = tmp_path / f"cal-{robot}.yaml"
    data = {
        "format": 1,
        "robot": robot,
        "board": "biboard",
        "parameters": {"robot.motor.max_speed_rad_s": {"value": value, "low": 1.6, "high": 15.0}},
    }
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_sweep_takes_the_calibration_as_its_keys(tmp_path):
    from sweep.calibration import expand_calibration

    argv = expand_calibration(["robot=bittle", f"robot.calibration={_calibration_file(tmp_path)}", "grid=none"])
    assert argv == ["robot=bittle", "grid=none", "robot.board.name=biboard", "robot.motor.max_speed_rad_s=3.2"]


def test_a_sweep_refuses_a_calibration_from_another_robot(tmp_path):
    run = tmp_path / "run"
    cal = _calibration_file(tmp_path, robot="laikago")
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", "robot=bittle", f"robot.calibration={cal}", f"hydra.run.dir={run}"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    err = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(err) == 1 and "fitted on robot 'laikago'" in err[0] and not run.exists()


def test_a_sweep_refuses_a_calibrated_value_out_of_its_range(tmp_path):
    from sweep.calibration import expand_calibration
    from sweep.config.errors import ConfigError

    with pytest.raises(ConfigError, match="not a number within its range"):
        expand_calibration(["robot=bittle", f"robot.calibration={_calibration_file(tmp_path, value=40.0)}"])
