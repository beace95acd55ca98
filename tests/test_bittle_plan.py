"""What a replay would send, without a robot: the dry run is deterministic and equals the simulation's angles.

Expected angles are computed here independently, with the cpg package and the robot description only.
"""

import dataclasses
import math
import re

import numpy as np
import pytest
import yaml
from support import BITTLE

import cpg
from bittle import cli
from bittle.config_file import load_config
from bittle.dry_run import read_dry_run
from bittle.plan import CLAMP_TOLERANCE_DEG, ClampRefused, check_plan, frames, make_plan, refuse_clamping
from sweep import compose_config, simulate, trial_spec
from sweep.config.identity import cell_key
from sweep.trial.robot import JointConversion
from sweep.trial.spec import trial_config

RATE_HZ = 50.0
DURATION_S = 4.0
RAMP_S = 2.0


def expected_frames(overrides, seed, rate_hz, duration_s, ramp_s):
    """(t, firmware angles (n, 16)) from cpg + JointConversion + the description's firmware section."""
    trial = trial_spec(compose_config(overrides))
    spec = trial.controller.spec
    hopf = dataclasses.replace(spec.hopf, ramp_s=ramp_s)
    net = cpg.HopfNetwork(hopf, spec.coupling, spec.integrator)
    conv = JointConversion.of(trial.robot)
    fw = trial.robot.firmware
    steps = round(1 / rate_hz / spec.cpg_dt)
    assert abs(steps * spec.cpg_dt - 1 / rate_hz) < 1e-12
    x, y = cpg.initial_state(seed, spec.init_scale)
    n = round(duration_s * rate_hz)
    t = np.arange(n) / rate_hz
    out = np.zeros((n, 16), dtype=int)
    for k in range(n):
        hip, knee = cpg.joint_angles(*net.outputs(x, y, t[k]), spec.mapping)
        mh, mk = conv.model_angles(hip, knee)
        for i, leg in enumerate(cpg.LEGS):
            h = round(fw.hip_sign * math.degrees(mh[i]) + fw.hip_offset_deg)
            kn = round(fw.knee_sign * math.degrees(mk[i]) + fw.knee_offset_deg)
            out[k, fw.legs[leg].hip_index] = min(max(h, fw.hip_limits_deg[0]), fw.hip_limits_deg[1])
            out[k, fw.legs[leg].knee_index] = min(max(kn, fw.knee_limits_deg[0]), fw.knee_limits_deg[1])
        x, y = net.step(x, y, spec.cpg_dt, steps)
    return t, out


def dry_run(path, out, *extra):
    args = ["replay", str(path), "--dry-run", str(out), "--duration", str(DURATION_S), "--rate", str(RATE_HZ), *extra]
    return cli.main(args)


def test_dry_run_is_identical_across_runs_and_equals_the_mapping(bittle_config_file, tmp_path, capsys):
    cfg = bittle_config_file
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    assert dry_run(cfg, a, "--seed", "3") == 0
    assert dry_run(cfg, b, "--seed", "3") == 0
    assert a.read_bytes() == b.read_bytes()
    t, angles = read_dry_run(a)
    t_exp, exp = expected_frames(BITTLE, 3, RATE_HZ, DURATION_S, RAMP_S)
    assert len(t) == round(DURATION_S * RATE_HZ) == 200
    np.testing.assert_allclose(t, t_exp, atol=1e-6)
    np.testing.assert_array_equal(angles, exp)
    assert not angles[:, :8].any()  # head, tail, unused joints at zero
    assert angles[0, 8:].tolist() == [30] * 8  # the ramp starts at the mapping's base: balance
    assert np.ptp(angles[-50:, 8]) >= 10  # and reaches a real stride (deg) once the ramp is over
    # every line carries the bytes that would be sent, and they decode to the same angles
    lines = [line.split() for line in a.read_text().splitlines() if not line.startswith("#")]
    frame = bytes.fromhex(lines[120][17])
    assert len(frame) == 18 and frame[:1] == b"L" and frame[-1:] == b"~"
    assert [v - 256 if v > 127 else v for v in frame[1:17]] == angles[120].tolist()
    assert "dry run: wrote 200 frames" in capsys.readouterr().out


def test_another_seed_gives_another_start(bittle_config_file, tmp_path):
    starts = {}
    for seed in (0, 1):
        assert dry_run(bittle_config_file, tmp_path / f"{seed}.txt", "--seed", str(seed), "--ramp", "0") == 0
        _, angles = read_dry_run(tmp_path / f"{seed}.txt")
        _, expected = expected_frames(BITTLE, seed, RATE_HZ, DURATION_S, 0.0)
        np.testing.assert_array_equal(angles, expected, err_msg=f"seed {seed}")  # the oscillators' start of this seed
        starts[seed] = angles[0, 8:]
    # the seeds' first frames differ by whole degrees on the legs (a seed sets where the oscillators start)
    assert np.abs(starts[0] - starts[1]).max() >= 1, starts


def test_frames_equal_the_simulations_targets(config_file):
    """With the simulation's ramp and rate, frame k is the Bittle trial's control step k in firmware degrees."""
    overrides = [*BITTLE, "cpg.ramp_s=1.0", "trial.duration_s=2.0"]
    spec = trial_spec(compose_config(overrides))
    _, rec = simulate(spec, 5, record=True)
    rate = 1 / spec.control_dt
    plan = make_plan(load_config(config_file(overrides)), rate, 2.0, ramp_s=1.0, seed=5)
    sent = np.array([f.angles for f in frames(plan)])
    n = min(len(sent), len(rec.targets))
    assert n >= 0.5 * rate  # at least half a second before any fall
    fw = spec.robot.firmware
    for i, leg in enumerate(cpg.LEGS):
        hip = np.round(fw.hip_sign * np.degrees(rec.targets[:n, i]) + fw.hip_offset_deg)
        knee = np.round(fw.knee_sign * np.degrees(rec.targets[:n, 4 + i]) + fw.knee_offset_deg)
        np.testing.assert_array_equal(sent[:n, fw.legs[leg].hip_index], hip, err_msg=f"{leg} hip")
        np.testing.assert_array_equal(sent[:n, fw.legs[leg].knee_index], knee, err_msg=f"{leg} knee")


def test_clamping_beyond_the_tolerance_is_refused_naming_the_joints(config_file, tmp_path, capsys):
    overrides = [*BITTLE, "mapping.knee_range=2.5"]  # knees swing far below their safe lower limit
    cfg = config_file(overrides)
    check = check_plan(make_plan(load_config(cfg), RATE_HZ, DURATION_S, RAMP_S))
    assert check.worst_clamp_deg > CLAMP_TOLERANCE_DEG
    assert {c.name for c in check.clamps} == {"LF knee", "RF knee", "LH knee", "RH knee"}
    with pytest.raises(ClampRefused, match=r"joint 1[2-5] \((LF|RF|LH|RH) knee\) by \d+ deg below its lower limit"):
        refuse_clamping(check, allow_clamp=False)

    out = tmp_path / "out.txt"
    assert dry_run(cfg, out) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "more than 3 deg" in err and "LF knee" in err and "--allow-clamp" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()

    assert dry_run(cfg, out, "--allow-clamp") == 0
    _, angles = read_dry_run(out)
    lo = trial_spec(compose_config(BITTLE)).robot.firmware.knee_limits_deg[0]
    assert angles[:, 12:].min() == lo  # clamped exactly to the limit


def test_small_clamping_is_accepted_without_the_flag(config_file):
    spec = trial_spec(compose_config(BITTLE))
    lo = spec.robot.firmware.knee_limits_deg[0]
    # put the knee's base 2 deg below the lower limit: every frame clamped by 2-ish deg at rest
    base = math.radians(lo - 2)
    cfg = config_file([*BITTLE, f"mapping.knee_base={base}", "mapping.knee_range=0"])
    check = check_plan(make_plan(load_config(cfg), RATE_HZ, 1.0, RAMP_S))
    assert check.worst_clamp_deg == 2
    refuse_clamping(check, allow_clamp=False)  # no raise


def test_a_laikago_config_warns_of_another_body(config_file, tmp_path, capsys):
    cfg = config_file(["grid=none"])  # robot=laikago: no firmware section
    out = tmp_path / "out.txt"
    code = dry_run(cfg, out)
    err = capsys.readouterr().err
    assert "warning: this config was tuned on robot 'laikago', not on the Bittle" in err
    assert code == cli.EXIT_USAGE and "refused" in err  # Table I's knee (-0.8 rad - y) is far below the limit
    assert dry_run(cfg, out, "--allow-clamp") == 0
    assert "tuned on robot 'laikago'" in capsys.readouterr().err
    _, angles = read_dry_run(out)
    fw = trial_spec(compose_config(BITTLE)).robot.firmware
    assert angles[:, 8:12].min() >= fw.hip_limits_deg[0] and angles[:, 8:12].max() <= fw.hip_limits_deg[1]
    assert angles[:, 12:].min() >= fw.knee_limits_deg[0]


def test_the_config_key_is_the_sweeps_cell_key(bittle_config_file):
    plan = make_plan(load_config(bittle_config_file))
    assert plan.config_key == cell_key(trial_config(compose_config(BITTLE)))


def test_a_bittle_config_gives_no_warning(bittle_config_file, tmp_path, capsys):
    assert dry_run(bittle_config_file, tmp_path / "o.txt") == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize(
    "args, match",
    [
        (["--rate", "0"], r"--rate must be in \(0, 100\] Hz, got 0.0"),
        (["--rate", "500"], r"--rate must be in \(0, 100\] Hz, got 500.0"),
        (["--duration", "-1"], "--duration must be > 0 s, got -1.0"),
        (["--ramp", "-2"], "--ramp must be >= 0 s, got -2.0"),
        (["--seed", "-1"], "--seed must be an integer >= 0, got -1"),
    ],
)
def test_bad_options_are_named(bittle_config_file, tmp_path, capsys, args, match):
    cfg = bittle_config_file
    assert cli.main(["replay", str(cfg), "--dry-run", str(tmp_path / "o.txt"), *args]) == cli.EXIT_USAGE
    assert re.search(match, capsys.readouterr().err)


def test_bad_config_files_are_named(bittle_config_file, tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    assert cli.main(["replay", str(missing), "--dry-run", str(tmp_path / "o.txt")]) == cli.EXIT_USAGE
    assert f"config file {missing} not found" in capsys.readouterr().err
    run = tmp_path / "run"  # a run directory given for its best config: the file it needs is named
    run.mkdir()
    assert cli.main(["replay", str(run), "--dry-run", str(tmp_path / "o.txt")]) == cli.EXIT_USAGE
    assert f"{run} is a directory: expected a resolved config file such as {run / 'best.yaml'}" in (
        capsys.readouterr().err
    )
    partial = tmp_path / "partial.yaml"
    partial.write_text(yaml.safe_dump({"gait": {"name": "trot"}}))
    assert cli.main(["replay", str(partial), "--dry-run", str(tmp_path / "o.txt")]) == cli.EXIT_USAGE
    assert "lacks the config groups controller, cpg, mapping, robot, sim, trial, perturb" in capsys.readouterr().err
    typo = yaml.safe_load(bittle_config_file.read_text())
    typo["cpg"]["omega_stanse"] = 3.0
    partial.write_text(yaml.safe_dump(typo))
    assert cli.main(["replay", str(partial), "--dry-run", str(tmp_path / "o.txt")]) == cli.EXIT_USAGE
    assert "cpg.omega_stanse is not a config key" in capsys.readouterr().err


def test_replay_needs_a_port_or_a_dry_run(bittle_config_file, capsys):
    assert cli.main(["replay", str(bittle_config_file)]) == cli.EXIT_USAGE
    assert "needs --port" in capsys.readouterr().err
