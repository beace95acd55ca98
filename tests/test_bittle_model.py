"""The Bittle model: dimensions and mass as described, firmware joint convention, standing in balance."""

import math

import numpy as np
import pytest

from cpg import LEGS
from sweep import compose_config, simulate, trial_spec
from sweep.trial.robots.bittle import build
from sweep.trial.world import World, pb

DEG = math.pi / 180


@pytest.fixture(scope="module")
def world():
    spec = trial_spec(compose_config(["robot=bittle"]))
    w = World(spec.robot, spec.sim)
    yield w
    w.close()


def pose(world: World, hip_deg: float, knee_deg: float) -> dict[str, np.ndarray]:
    """Put every joint at the given firmware angles (no physics step); world positions of the joint frames."""
    world.reset()
    pose = np.concatenate((np.full(4, hip_deg * DEG), np.full(4, knee_deg * DEG)))
    for j, q in zip(world.driven, pose, strict=True):
        pb.resetJointState(world.body, j, q, physicsClientId=world.client)
    out = {}
    for name, j in world.link_index.items():
        if j >= 0:
            out[name] = np.array(
                pb.getLinkState(world.body, j, computeForwardKinematics=1, physicsClientId=world.client)[4]
            )
    return out


def test_the_committed_urdf_is_the_generators_output():
    assert build.URDF_PATH.read_text() == build.urdf()


def test_mass_leg_lengths_and_shoulder_spacing_read_back_from_the_loaded_model(world):
    assert world.mass_kg == pytest.approx(0.2735, abs=1e-6)
    assert world.body_length_m == pytest.approx(0.200, abs=1e-3)
    p = pose(world, 0, 0)
    lf, rf, lh = p["LF_thigh"], p["RF_thigh"], p["LH_thigh"]
    assert lf[0] - lh[0] == pytest.approx(0.105, abs=1e-6)  # shoulders front-to-back
    assert lf[1] - rf[1] == pytest.approx(0.097, abs=1e-6)  # shoulders side-to-side
    for leg in LEGS:
        shoulder, knee, foot = p[f"{leg}_thigh"], p[f"{leg}_shank"], p[f"{leg}_foot"]
        assert np.hypot(*(knee - shoulder)[[0, 2]]) == pytest.approx(0.046, abs=1e-6)  # thigh
        assert np.linalg.norm(foot - knee) == pytest.approx(0.048, abs=1e-6)  # shank
        assert abs(foot[1]) == pytest.approx(0.034, abs=1e-6)  # foot track 68 mm
        # zero pose: thigh straight down, shank pointing forward
        assert knee[2] - shoulder[2] == pytest.approx(-0.046, abs=1e-6)
        assert foot[0] - knee[0] == pytest.approx(0.048, abs=1e-6)


def test_balance_puts_each_foot_under_its_shoulder_and_rest_folds_the_legs(world):
    p = pose(world, 30, 30)  # the firmware's balance: +30 deg on joints 8-15
    for leg in LEGS:
        shoulder, knee, foot = p[f"{leg}_thigh"], p[f"{leg}_shank"], p[f"{leg}_foot"]
        assert knee[0] < shoulder[0]  # +shoulder swings the knee (and foot) backward
        assert foot[0] == pytest.approx(shoulder[0], abs=0.002)
        assert shoulder[2] - foot[2] + build.FOOT_R == pytest.approx(0.0869, abs=0.001)
    p = pose(world, 75, -55)  # the firmware's rest
    for leg in LEGS:
        shoulder, knee, foot = p[f"{leg}_thigh"], p[f"{leg}_shank"], p[f"{leg}_foot"]
        assert knee[0] - shoulder[0] == pytest.approx(-0.046 * math.sin(75 * DEG), abs=1e-4)  # thigh back
        assert foot[0] - knee[0] == pytest.approx(0.048 * math.cos(20 * DEG), abs=1e-4)  # shank forward
        assert foot[2] < knee[2]  # 20 deg below horizontal


def test_standing_in_balance_for_5_s_at_the_real_robots_height():
    cfg = compose_config(
        ["robot=bittle", "mapping.hip_range=0", "mapping.knee_range=0", "trial.duration_s=5", "trial.record=true"]
    )
    spec = trial_spec(cfg)
    assert spec.controller.spec.mapping.hip_base == pytest.approx(
        30 * DEG
    ) and spec.controller.spec.mapping.knee_base == pytest.approx(30 * DEG)
    row, rec = simulate(spec, 0)
    assert row["status"] == "ok"
    real = 0.090  # shoulder axis above the floor in balance (Petoi)
    assert np.all(np.abs(rec.pos[:, 2] - real) < 0.01), (rec.pos[:, 2].min(), rec.pos[:, 2].max())
    assert np.all(np.abs(rec.rpy[:, :2]) < 0.02)


@pytest.mark.slow
def test_a_trot_on_the_measured_model_stays_up_near_the_papers_physical_speed_within_the_servo_limits():
    best = ["cpg.omega_stance=3", "cpg.omega_swing=4.5", "mapping.hip_range=0.3", "mapping.knee_range=0.15"]
    row = simulate(trial_spec(compose_config(["robot=bittle", *best])), 0)[0]  # grid=bittle's best (results/bittle)
    assert row["status"] == "ok", row
    assert row["speed_bls"] > 0.6  # the paper's real Bittle: 0.68 BL/s; this cell, 5 seeds: docs/results/bittle.md
    assert row["slew_saturation"] < 0.15 and row["torque_saturation"] < 0.15
    assert 0 < row["frame_rate_hz"] <= 50  # the BiBoard's pace for this gait, at most the 50 Hz commands
