"""Perturbations (sweep/trial/perturb/): every key does what it says, draws from the trial's seed, and leaves nothing
behind in the world for the next trial."""

import json

import numpy as np
import pytest
from support import BITTLE, same_row

from sweep import ConfigError, compose_config, run_trial, simulate, trial_spec
from sweep.config.identity import trial_seed
from sweep.trial.perturb import Perturbations, terrain
from sweep.trial.spec import trial_config

WALK = ["grid=none", "cpg.omega_stance=3.5", "cpg.omega_swing=4.5", "trial.duration_s=3"]
"""A fast Laikago trot (the default grid's best region), 3 s."""


def row(*overrides: str, seed: int = 1) -> dict:
    return run_trial(compose_config([*WALK, *overrides]), seed)


@pytest.mark.slow
def test_a_perturbed_trial_leaves_nothing_behind_the_next_unperturbed_trial_is_the_same_bit_for_bit():
    """PyBullet's restoreState does not undo changeDynamics: setup sets every value each trial."""
    before = row()
    everything = [
        "perturb.ground_friction=0.6",
        "perturb.restitution=0.4",
        "perturb.mass_scale=1.1",
        "perturb.added_mass_kg=3",
        "perturb.motor_strength=0.9",
        "perturb.latency_s=0.008333333333333333",
        "perturb.slope_deg=3",
        "perturb.com_offset_m=[0.02,0,0]",
        "perturb.terrain_amplitude_m=0.02",
        "perturb.push_dv=[0,0.3,0]",
    ]
    perturbed = row(*everything)
    assert perturbed["status"] in ("ok", "fell") and perturbed["distance_m"] != before["distance_m"]
    assert same_row(before, row())
    for one in everything:  # each change alone, then the nominal trial again
        row(one)
        assert same_row(before, row()), one


def test_a_push_of_zero_changes_nothing_and_a_huge_push_sideways_makes_the_laikago_fall():
    base = row()
    assert same_row(base, row("perturb.push_dv=[0,0,0]", "perturb.push_every_s=0.5"))
    huge = row("perturb.push_dv=[0,5,0]", "perturb.push_at_s=1")
    assert huge["status"] == "fell" and huge["fall_time_s"] < 2.0
    assert huge["push_impulse_n_s"] == pytest.approx(5 * huge["mass_kg"])


def test_pushes_repeat_every_period_within_the_trial():
    spec = trial_spec(
        compose_config([*WALK, "perturb.push_dv=[0,0.1,0]", "perturb.push_at_s=0.5", "perturb.push_every_s=1"])
    )
    assert [t for t, _ in Perturbations(spec.perturb, 0).events] == [0.5, 1.5, 2.5]


def test_without_friction_the_robot_does_not_advance():
    for key in ("sim.ground_friction=0", "perturb.ground_friction=0"):
        r = row(key)
        assert abs(r["distance_m"]) < 0.05, (key, r["distance_m"])
    assert row()["distance_m"] > 3.0


def test_added_mass_is_in_the_row_and_in_the_cost_of_transport():
    base, loaded = row(), row("perturb.added_mass_kg=5", "perturb.added_mass_frac=0.1")
    assert loaded["mass_kg"] == pytest.approx(base["mass_kg"] * 1.1 + 5)
    for r in (base, loaded):  # cost of transport = joint work / (m g d), with the payload's m
        assert r["cost_of_transport"] == pytest.approx(r["energy_j"] / (r["mass_kg"] * 9.81 * r["distance_m"]))
    assert row("perturb.mass_scale=0.8")["mass_kg"] == pytest.approx(0.8 * base["mass_kg"])


def test_extra_latency_and_motor_strength_equal_the_robots_own_latency_and_torque():
    """Two oracles: the perturbation's delay line and torque scale are the actuator's latency and force limit."""
    seed = 3
    own = run_trial(compose_config([*WALK, "robot.motor.latency_s=0.0125", "robot.motor.force_nm=80"]), seed)
    extra = run_trial(compose_config([*WALK, "perturb.latency_s=0.0125", "perturb.motor_strength=0.8"]), seed)
    assert same_row(own, extra)


def test_a_slope_is_gravity_tilted_along_the_heading_uphill_slower_downhill_faster():
    flat, up, down = row(), row("perturb.slope_deg=5"), row("perturb.slope_deg=-5")
    assert up["distance_m"] < flat["distance_m"] < down["distance_m"]


def test_a_centre_of_mass_moved_forward_loads_the_front_legs():
    """Standing in the pose, the body pitches nose down (positive pitch) as its centre of mass moves forward; the
    engine reports the base at its centre of mass, so positions are the centre of mass's."""
    from sweep.trial.world import World

    spec = trial_spec(compose_config(["grid=none"]))
    world = World(spec.robot, spec.sim)
    pitch = {}
    try:
        for offset in (0.0, 0.1, -0.1, 0.0):
            assert world.set_model((offset, 0.0, 0.0), None) == (offset != 0.0 or 0.1 in pitch)
            world.reset()
            world.hold(world.standing_targets())
            world.advance(480)
            pitch.setdefault(offset, []).append(world.sense()[1][1])
    finally:
        world.close()
    assert pitch[0.1][0] > pitch[0.0][0] > pitch[-0.1][0]
    assert pitch[0.0][0] == pitch[0.0][1]  # back to the nominal model, bit for bit


@pytest.mark.slow
def test_a_heightfield_of_amplitude_zero_is_the_flat_floor_and_a_seeded_one_is_the_seeds():
    assert same_row(row(), row("perturb.terrain_amplitude_m=0", "perturb.terrain_feature_m=0.2"))
    spec = trial_spec(compose_config([*WALK, "perturb.terrain_amplitude_m=0.05", "perturb.terrain_feature_m=0.3"]))
    p = spec.perturb.config

    def field(seed):
        return terrain(p, np.random.default_rng([seed, 1]), 0.58, 10.0)[0]

    a, b, c = field(1), field(1), field(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.abs(a).max() == pytest.approx(0.05) and a[16, a.shape[1] // 2] == 0.0  # flat where the robot spawns
    boxes = terrain(
        trial_spec(compose_config([*WALK, "perturb.terrain=boxes", "perturb.terrain_amplitude_m=0.04"])).perturb.config,
        np.random.default_rng(0),
        0.58,
        10.0,
    )[0]
    assert boxes.min() == 0.0 and 0.03 < boxes.max() <= 0.04 and 0.1 < (boxes > 0).mean() < 0.4
    # the same trial twice (another terrain between) is the same row; another seed walks another floor
    on = [f"perturb.{k}" for k in ("terrain_amplitude_m=0.05", "terrain_feature_m=0.3")]
    first = row(*on, seed=1)
    row(*on, seed=2)
    assert same_row(first, row(*on, seed=1))
    assert row(*on, seed=2)["distance_m"] != first["distance_m"]


def test_randomisation_draws_from_the_trials_seed_within_the_ranges_and_keeps_the_seeds():
    cfg = compose_config([*WALK, "randomize=laikago"])
    spec = trial_spec(cfg)
    ranges = spec.perturb.config.randomize
    a, b, c = (Perturbations(spec.perturb, s).drawn for s in (5, 5, 6))
    assert a == b != c and set(a) == set(ranges)
    lo, hi = ranges["ground_friction"]
    assert lo <= a["ground_friction"] <= hi
    steps = a["latency_s"] / spec.sim.dt
    assert steps == pytest.approx(round(steps))
    r = run_trial(cfg, 5)
    assert json.loads(r["randomized"]) == a
    assert r["mass_kg"] == pytest.approx(
        25.567 * a["mass_scale"] * (1 + a["added_mass_frac"] / a["mass_scale"]), rel=1e-3
    )
    nominal = trial_config(compose_config(WALK))
    assert trial_seed(trial_config(cfg), 0) == trial_seed(nominal, 0)  # the same starts as without


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("perturb.ground_friction=-0.5", r"perturb\.ground_friction must be >= 0, got -0\.5"),
        ("sim.ground_friction=-1", r"sim\.ground_friction must be >= 0, got -1\.0"),
        ("perturb.push_dv=[0,1]", r"perturb\.push_dv must be a vector of 3"),
        ("perturb.com_offset_m=[0,1,0,0]", r"perturb\.com_offset_m must be a vector of 3"),
        ("perturb.terrain_amplitude_m=0.6", r"perturb\.terrain_amplitude_m must be below the robot's height \(0\.445"),
        ("perturb.restitution=1.5", r"perturb\.restitution must be between 0 and 1"),
        ("perturb.mass_scale=0", r"perturb\.mass_scale must be > 0"),
        ("perturb.motor_strength=-1", r"perturb\.motor_strength must be > 0"),
        ("perturb.latency_s=0.01", r"perturb\.latency_s = 0\.01 s is not a whole number of sim\.dt"),
        ("perturb.terrain=stairs", r"perturb\.terrain must be one of bumps, boxes, got 'stairs'"),
        ("perturb.slope_deg=45", r"perturb\.slope_deg must be between -30 and 30"),
        ("perturb.push_every_s=0", r"perturb\.push_every_s must be > 0"),
        ("+perturb.randomize.mass_scale=[1.2,0.8]", r"perturb\.randomize\.mass_scale must be a range \[low, high\]"),
        ("+perturb.randomize.mass_scale=[0,1]", r"perturb\.randomize\.mass_scale must be > 0, got 0\.0"),
        ("+perturb.randomize.terrain=[0,1]", r"perturb\.randomize\.terrain is not a key that can be randomised"),
        ("+perturb.randomize.push_dv=[[0,1],[0,1]]", r"perturb\.randomize\.push_dv must be three ranges"),
        ("perturb.max_speed_rad_s=-1", r"perturb\.max_speed_rad_s must be > 0, got -1\.0"),
        ("+perturb.randomize.max_speed_rad_s=[0,9]", r"perturb\.randomize\.max_speed_rad_s must be > 0, got 0\.0"),
    ],
)
def test_every_perturbation_key_is_checked_naming_it(override, message):
    with pytest.raises(ConfigError, match=message):
        trial_spec(compose_config(["grid=none", override]))


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (  # a push after the run phase would leave the trial unpushed while its row reported the impulse
            ["trial.duration_s=2", "perturb.push_dv=[0,5,0]", "perturb.push_at_s=2"],
            r"perturb\.push_at_s must be within the trial's run phase \(before trial\.duration_s = 2 s\), got 2\.0",
        ),
        (["perturb.push_dv=[0,5,0]", "perturb.push_at_s=50"], r"perturb\.push_at_s must be within the trial's run"),
        (  # a period finer than the control loop would schedule ~1e9 events
            ["perturb.push_dv=[0,5,0]", "perturb.push_every_s=1e-9"],
            r"perturb\.push_every_s must be >= the control period \(0\.0166667 s, sim\.dt \* sim\.control_every\)",
        ),
        (
            ["trial.duration_s=4", "+perturb.randomize.push_at_s=[4,5]", "perturb.push_dv=[0,1,0]"],
            r"perturb\.randomize\.push_at_s must be within the trial's run phase .*got 4\.0",
        ),
        (  # a randomised push with a zero low end can still push: the fixed time is checked, and named as set
            ["trial.duration_s=2", "perturb.push_at_s=50", "+perturb.randomize.push_dv=[[0,1],[0,0],[0,0]]"],
            r"^perturb\.push_at_s must be within the trial's run phase .*got 50\.0",
        ),
    ],
)
def test_a_push_that_cannot_happen_within_the_trial_is_refused(overrides, message):
    with pytest.raises(ConfigError, match=message):
        trial_spec(compose_config(["grid=none", *overrides]))
    ok = ["grid=none", "trial.duration_s=2", "perturb.push_dv=[0,5,0]", "perturb.push_at_s=1.9"]
    assert trial_spec(compose_config(ok)).perturb.config.push_at_s == 1.9  # the last moment of the run is fine


def test_a_randomised_push_drawn_past_the_run_is_not_applied_and_its_row_says_no_impulse():
    """Only the low end of a randomised push time must fall within the run; a draw past it is no push."""
    cfg = ["grid=none", "trial.duration_s=1", "perturb.push_dv=[0,1,0]", "+perturb.randomize.push_at_s=[0.5,1.5]"]
    spec = trial_spec(compose_config(cfg))
    drawn = {seed: Perturbations(spec.perturb, seed) for seed in range(40)}
    late = [p for p in drawn.values() if p.config.push_at_s >= 1.0]
    early = [p for p in drawn.values() if p.config.push_at_s < 1.0]
    assert len(late) >= 5 and len(early) >= 5  # both kinds among the draws (half each)
    assert all(not p.events for p in late) and all(len(p.events) == 1 for p in early)


def test_the_bittle_takes_its_perturbations_too():
    """A light robot with its own latency and whole-degree servos: payload, centre of mass and pushes apply."""
    base = [*BITTLE, "trial.duration_s=2"]
    nominal = run_trial(compose_config(base), 0)
    loaded = run_trial(
        compose_config(
            [
                *base,
                "perturb.added_mass_kg=0.04",
                "perturb.com_offset_m=[0.012,0,0]",
                "perturb.push_dv=[0,0.1,0]",
                "perturb.push_at_s=1",
            ]
        ),
        0,
    )
    assert loaded["status"] in ("ok", "fell") and loaded["mass_kg"] == pytest.approx(nominal["mass_kg"] + 0.04)
    assert loaded["push_impulse_n_s"] == pytest.approx(0.1 * loaded["mass_kg"])
    assert same_row(nominal, run_trial(compose_config(base), 0))


def test_a_recorded_trial_and_a_swept_one_see_the_same_perturbation():
    spec = trial_spec(compose_config([*WALK, "perturb.slope_deg=4", "perturb.added_mass_kg=2"]))
    swept, _ = simulate(spec, 2)
    recorded, rec = simulate(spec, 2, record=True)
    assert same_row(swept, recorded) and len(rec.t) > 0


@pytest.mark.slow
def test_the_servo_slew_of_a_trial_slows_the_bittles_joints_and_is_drawn_by_its_preset():
    """perturb.max_speed_rad_s replaces robot.motor.max_speed_rad_s for the trial: the servos turn slower at
    250 deg/s than at 857 deg/s (impacts can still spin a joint past its servo's limit); randomize=bittle_envelope
    draws it (and the floor) per seed."""
    base = [*BITTLE, "robot.delivery=skill", "trial.duration_s=2"]
    slow = run_trial(compose_config([*base, "perturb.max_speed_rad_s=4.363"]), 0)
    fast = run_trial(compose_config([*base, "perturb.max_speed_rad_s=14.96"]), 0)
    assert slow["joint_speed_peak_rad_s"] < fast["joint_speed_peak_rad_s"] and slow["speed_bls"] != fast["speed_bls"]
    assert same_row(
        run_trial(compose_config(base), 0), run_trial(compose_config([*base, "perturb.max_speed_rad_s=null"]), 0)
    )
    spec = trial_spec(compose_config([*base, "randomize=bittle_envelope"]))
    draws = [Perturbations(spec.perturb, seed).config for seed in range(20)]
    assert all(4.363 <= c.max_speed_rad_s <= 14.96 and 0.3 <= c.ground_friction <= 0.6 for c in draws)
    assert len({c.max_speed_rad_s for c in draws}) == 20


def test_a_servo_slew_on_the_pd_law_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"perturb\.max_speed_rad_s must be null: .* robot\.motor\.law is pd"):
        trial_spec(compose_config(["grid=none", "robot/motor=unitree", "perturb.max_speed_rad_s=5"]))
