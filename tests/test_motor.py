"""The robots' real joints (robot.envelope), the explicit PD motor model and what every row says about both."""

from __future__ import annotations

import math

import numpy as np
import pybullet_data
import pytest

from sweep import ConfigError, compose_config
from sweep.config.schema import FeasibilityConfig
from sweep.trial.effort import _feasibility
from sweep.trial.episode import run_trial
from sweep.trial.motor import Envelope, pd_max_dt
from sweep.trial.spec import trial_config, trial_spec
from sweep.trial.world import World, close_worlds, pb

UNITREE_DEG = {"abduction": (-50.0, 60.0), "hip": (-30.0, 225.0), "knee": (-159.0, -35.0)}  # const.xacro
SHORT = ["grid=none", "trial.duration_s=2.0", "trial.settle_s=0.5"]


def _leg_angles(body: int, c: int, hip: int, knee: int, toe: int) -> tuple[float, float]:
    """Unitree's thigh and calf angles of a leg as posed: the thigh's line (hip axis to knee axis) from straight
    down, positive with the toe backward; the shank's (knee axis to toe) relative to it."""

    def at(j: int) -> np.ndarray:
        return np.array(pb.getLinkState(body, j, computeForwardKinematics=1, physicsClientId=c)[4])

    h, k, t = at(hip), at(knee), at(toe)
    thigh = math.atan2(-(k - h)[0], -(k - h)[2])
    return thigh, math.atan2(-(t - k)[0], -(t - k)[2]) - thigh


def test_the_laikago_envelope_is_unitrees_mapped_onto_the_urdf_as_its_geometry_measures():
    robot = trial_spec(compose_config(["grid=none"])).robot
    c = pb.connect(pb.DIRECT)
    try:
        path = f"{pybullet_data.getDataPath()}/laikago/{robot.urdf.split('/')[-1]}"
        body = pb.loadURDF(path, [0, 0, 1], useFixedBase=True, physicsClientId=c)
        info = [pb.getJointInfo(body, j, physicsClientId=c) for j in range(pb.getNumJoints(body, physicsClientId=c))]
        joint = {i[1].decode(): i[0] for i in info}
        link = {i[12].decode(): i[0] for i in info}
        for leg in robot.legs.values():
            hip, knee, toe = joint[leg.hip], joint[leg.knee], link[leg.foot_links[0]]
            thigh0, calf0 = _leg_angles(body, c, hip, knee, toe)
            pb.resetJointState(body, hip, 0.2, physicsClientId=c)
            pb.resetJointState(body, knee, -0.3, physicsClientId=c)
            thigh1, calf1 = _leg_angles(body, c, hip, knee, toe)
            assert thigh1 - thigh0 == pytest.approx(0.2, abs=1e-5)  # the signs agree
            assert calf1 - calf0 == pytest.approx(-0.3, abs=1e-5)
            for group, zero in (("hip", thigh0), ("knee", calf0)):  # URDF = Unitree - (Unitree's angle at URDF 0)
                lo, hi = getattr(robot.envelope, group).range_rad
                want = [math.radians(d) - zero for d in UNITREE_DEG[group]]
                assert [lo, hi] == pytest.approx(want, abs=2e-4), group
            pb.resetJointState(body, hip, 0.0, physicsClientId=c)
            pb.resetJointState(body, knee, 0.0, physicsClientId=c)
        for name in robot.fixed_joints:  # +abduction moves the toe outward on every leg, as on Unitree's left legs
            side = 1.0 if name.startswith(("FL", "RL")) else -1.0
            toe = link["toe" + name[:2]]
            y0 = pb.getLinkState(body, toe, computeForwardKinematics=1, physicsClientId=c)[4][1]
            pb.resetJointState(body, joint[name], 0.2, physicsClientId=c)
            y1 = pb.getLinkState(body, toe, computeForwardKinematics=1, physicsClientId=c)[4][1]
            assert side * (y1 - y0) > 0.05
        lo, hi = robot.envelope.abduction.range_rad
        assert [lo, hi] == pytest.approx([math.radians(d) for d in UNITREE_DEG["abduction"]])
    finally:
        pb.disconnect(physicsClientId=c)


def test_the_torque_speed_line_falls_from_the_peak_to_zero_and_braking_keeps_the_peak():
    e = Envelope(*(np.array([v]) for v in (40.0, 12.8, 0.0, -1.0, 1.0)))
    plus, minus = np.array([1.0]), np.array([-1.0])
    assert e.available(np.array([0.0]), plus)[0] == 40.0
    assert e.available(np.array([6.4]), plus)[0] == pytest.approx(20.0)
    assert e.available(np.array([12.8]), plus)[0] == 0.0
    assert e.available(np.array([6.4]), minus)[0] == 40.0  # torque against the motion
    assert e.clip(np.array([100.0]), np.array([6.4]))[0] == pytest.approx(20.0)
    assert e.clip(np.array([-100.0]), np.array([6.4]))[0] == -40.0
    assert e.outside(np.array([25.0, 15.0, 0.0]), np.array([6.4, 6.4, 13.0])).tolist() == [True, False, True]
    flat = Envelope(*(np.array([v]) for v in (40.0, 12.8, 6.4, -1.0, 1.0)))  # peak up to the corner
    assert flat.available(np.array([6.0]), plus)[0] == 40.0
    assert flat.available(np.array([9.6]), plus)[0] == pytest.approx(20.0)


def _explicit_pd_peak(kp: float, kd: float, inertia: float, dt: float, steps: int = 2000) -> float:
    """|angle| after ``steps`` of an explicit PD from 1 rad under semi-implicit Euler (the engine's integrator)."""
    x, v = 1.0, 0.0
    for _ in range(steps):
        v += dt * (-kp * x - kd * v) / inertia
        x += dt * v
    return abs(x)


@pytest.mark.parametrize(("kp", "kd", "inertia"), [(220.0, 2.0, 0.0086), (220.0, 0.3, 0.043), (50.0, 0.0, 0.01)])
def test_the_pd_step_bound_is_where_an_explicit_pd_starts_to_diverge(kp, kd, inertia):
    bound = pd_max_dt(kp, kd, inertia)
    assert _explicit_pd_peak(kp, kd, inertia, 0.98 * bound) < 10.0
    assert not _explicit_pd_peak(kp, kd, inertia, 1.02 * bound) < 1e3  # grows without bound (or overflows)


def test_the_first_limit_whose_allowance_runs_out_is_the_cause():
    limits = FeasibilityConfig(envelope_exceeded_max=0.1, range_exceeded_max=0.1, friction_cone_max=None, flight_max=0)
    n = 10
    envelope = np.zeros(n)
    envelope[6:] = 1  # 4 of 10 samples, the allowance of 1 runs out at physics step 7
    at = np.array([1, 3, 5, 7, 9])  # the contacts are read once a control step, at these physics steps
    flight = np.zeros(len(at))
    flight[4] = 1  # no flight allowed: crossed at the reading of physics step 9
    steps = {
        "envelope_exceeded_max": (envelope, n, None),
        "range_exceeded_max": (np.zeros(n), n, None),
        "friction_cone_max": (np.ones(len(at)), len(at), at),  # at the cone always, but not a limit
        "flight_max": (flight, len(at), at),
    }
    assert _feasibility(steps, limits) == {"feasible": False, "infeasible_cause": "envelope"}
    flight[4], flight[2] = 0, 1  # the reading of physics step 5, before the envelope's step 7
    assert _feasibility(steps, limits)["infeasible_cause"] == "flight"
    flight[2] = 0
    envelope[7:] = 0  # 1 of 10: within its 10 %
    assert _feasibility(steps, limits) == {"feasible": True, "infeasible_cause": ""}


def test_the_paper_model_row_says_it_left_the_envelope_and_the_unitree_model_stays_on_its_line():
    paper = run_trial(compose_config(SHORT), 1)
    real = run_trial(compose_config([*SHORT, "robot/motor=unitree"]), 1)
    close_worlds()
    assert paper["status"] != "error" and real["status"] != "error", (paper["error"], real["error"])
    assert paper["torque_peak_nm_knee"] > 60.0  # the URDF's 100 N*m cap, far above Unitree's 40
    assert paper["envelope_exceeded_share"] > 0.01 and paper["feasible"] is False
    assert paper["infeasible_cause"] == "envelope"
    assert real["torque_peak_nm_knee"] <= 40.0 + 1e-9 and real["torque_peak_nm_hip"] <= 40.0 + 1e-9
    assert real["torque_peak_nm_abduction"] <= 18.954 + 1e-9
    for row in (paper, real):
        assert 0 <= row["flight_share"] <= 1 and 0 <= row["friction_cone_share"] <= 1
        assert row["grf_peak_bw"] > 0.5 and row["power_peak_w"] >= row["power_mean_w"] > 0
        assert row["slip_speed_median_mps"] >= 0 and row["joint_speed_peak_rad_s"] > 0


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["robot.envelope.knee.peak_torque_nm=0"], "robot.envelope.knee.peak_torque_nm must be a number > 0, got 0"),
        (["robot.envelope.hip.no_load_speed_rad_s=-1"], "robot.envelope.hip.no_load_speed_rad_s must be a number > 0"),
        (["robot.envelope.knee.corner_speed_rad_s=12.794"], "so that the torque-speed line falls to 0 there"),
        (["robot.envelope.knee.range_rad=[0.5,-0.5]"], "robot.envelope.knee.range_rad must be [low, high]"),
        (["robot/motor=unitree", "robot.motor.pd.kd.hip=-2"], "robot.motor.pd.kd.hip must be a number >= 0, got -2"),
        (["robot/motor=unitree", "robot.motor.pd.kp.knee=-1"], "robot.motor.pd.kp.knee must be a number > 0"),
        (["robot/motor=unitree", "robot.motor.pd.torque_lag_s=-0.01"], "robot.motor.pd.torque_lag_s must be"),
        (["robot=bittle", "robot/motor=unitree"], "motor models robot 'bittle' defines (servo: robot/motor=<name>)"),
        (["robot.feasibility.envelope_exceeded_max=2"], "robot.feasibility.envelope_exceeded_max must be null or"),
    ],
)
def test_bad_motor_input_is_refused_naming_the_key_and_the_limit(overrides, message):
    with pytest.raises(ConfigError, match=None) as err:
        trial_spec(compose_config(["grid=none", *overrides]))
    assert message in str(err.value)


def test_a_step_too_coarse_for_the_gains_is_refused_before_any_trial_naming_the_bound():
    spec = trial_spec(compose_config(["grid=none", "robot/motor=unitree", "sim=laikago"]))  # the paper's 1/240 s
    with pytest.raises(ConfigError) as err:
        World(spec.robot, spec.sim)
    text = str(err.value)
    assert text.startswith("sim.dt must be <= ") and "robot.motor.pd.kp.knee=220.0" in text
    assert "got 0.004166666666666667" in text
    World(*(lambda s: (s.robot, s.sim))(trial_spec(compose_config(["grid=none", "robot/motor=unitree"])))).close()


def test_an_envelope_number_missing_is_refused_naming_it():
    groups = trial_config(compose_config(["grid=none"]))
    del groups["robot"]["envelope"]["hip"]["no_load_speed_rad_s"]
    with pytest.raises(ConfigError, match=r"robot\.envelope\.hip\.no_load_speed_rad_s"):
        trial_spec(groups)
