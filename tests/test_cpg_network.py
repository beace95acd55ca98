"""The oscillator network on its own: limit cycle, period, stance share, coupling effects, determinism."""

import math

import numpy as np
import pytest
from support import gait_coupling, table1

import cpg
from cpg.signals import rhythm

DT = 1 / 300  # s, the default cpg.dt


def run(params, gait="trot", seed=0, duration=12.0, integrator="rk4", dt=DT):
    K = gait_coupling(gait)
    net = cpg.HopfNetwork(params, K, integrator=integrator)
    x0, y0 = cpg.initial_state(seed)
    return net.rollout(x0, y0, dt, int(round(duration / dt)))


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_uncoupled_radius_converges_to_sqrt_mu(seed):
    for mu in (0.5, 1.0, 2.0):
        xs, ys = run(table1(gamma=0.0, mu=mu), seed=seed, duration=6.0)
        r = np.hypot(xs, ys)[-int(2 / DT) :]
        assert np.all(np.abs(r / math.sqrt(mu) - 1) < 0.02), (mu, r.min(), r.max())


@pytest.mark.parametrize(("w_stance", "w_swing"), [(4.0, 2.0), (2.0, 4.0), (3.0, 3.0), (4.5, 2.5), (2.5, 3.5)])
def test_uncoupled_period_and_stance_share_match_high_b_limit(w_stance, w_swing):
    p = table1(gamma=0.0, omega_stance=w_stance, omega_swing=w_swing)
    xs, ys = run(p, duration=12.0)
    rh = rhythm(xs, ys, DT, skip_s=4.0)
    expected = math.pi / (6 * w_stance) + math.pi / (6 * w_swing)
    assert p.uncoupled_period_s() == pytest.approx(expected)
    assert rh["period_s"] == pytest.approx(expected, rel=0.03)
    share = (math.pi / (6 * w_stance)) / expected
    assert np.all(np.abs(rh["y_positive_share"] - share) < 0.03), (rh["y_positive_share"], share)


def test_coupled_trot_is_a_stable_limit_cycle_larger_and_slower_than_uncoupled():
    p = table1(omega_stance=4.0, omega_swing=2.0)  # gamma = 5 (Table I)
    xs, ys = run(p, duration=20.0)
    early = rhythm(xs[: int(12 / DT)], ys[: int(12 / DT)], DT, skip_s=5.0)
    late = rhythm(xs, ys, DT, skip_s=12.0)
    assert late["period_spread"] < 0.01  # successive periods agree within 1 %
    assert np.max(cpg.signals.circular_distance(early["lags"], late["lags"])) < 0.01  # lags locked
    # Coupling changes the orbit: measured here 8.9 % longer period and 14 % larger radius (docs/results/cpg-rhythm.md).
    ratio = late["period_s"] / p.uncoupled_period_s()
    assert 1.07 < ratio < 1.11, ratio
    assert 1.12 < late["radius_mean"] / math.sqrt(p.mu) < 1.16, late["radius_mean"]


def test_rk4_step_size_is_converged():
    """The default step reproduces a fine-step reference; coarse steps drift (numbers in cpg/network.py)."""
    p = table1(omega_stance=4.0, omega_swing=2.0)
    ref = rhythm(*run(p, dt=1 / 8000, duration=8.0), 1 / 8000, skip_s=4.0)["period_s"]
    default = rhythm(*run(p, duration=8.0), DT, skip_s=4.0)["period_s"]
    coarse = rhythm(*run(p, dt=1 / 60, duration=8.0), 1 / 60, skip_s=4.0)["period_s"]
    assert abs(default / ref - 1) < 5e-5
    assert abs(coarse / ref - 1) > 1e-3  # the check can fail: a coarse step is visibly wrong


def test_rollout_and_step_agree_and_repeat_bit_for_bit():
    p = table1()
    net = cpg.HopfNetwork(p, gait_coupling("trot"))
    x0, y0 = cpg.initial_state(7)
    xs, ys = net.rollout(x0, y0, DT, 600)
    x, y = x0, y0
    for _ in range(30):
        x, y = net.step(x, y, DT, 20)
    np.testing.assert_array_equal(x, xs[-1])
    np.testing.assert_array_equal(y, ys[-1])
    xs2, ys2 = net.rollout(*cpg.initial_state(7), DT, 600)
    np.testing.assert_array_equal(xs, xs2)
    np.testing.assert_array_equal(ys, ys2)
    assert xs.shape == ys.shape == (601, 4)
    np.testing.assert_array_equal(xs[0], x0)


def test_seed_sets_the_initial_state():
    a, b = cpg.initial_state(1), cpg.initial_state(2)
    assert not np.array_equal(a[0], b[0])
    np.testing.assert_array_equal(cpg.initial_state(1)[0], a[0])
    assert np.all(np.abs(np.concatenate(a)) <= 0.1)


def test_compiled_step_matches_numpy_derivative():
    """The compiled integrator and the plain-numpy right-hand side are the same equations."""
    p = table1(omega_stance=3.5, omega_swing=2.5)
    net = cpg.HopfNetwork(p, gait_coupling("pace"), integrator="euler")
    x, y = cpg.initial_state(3, scale=0.8)
    dx, dy = net.derivative(x, y)
    x1, y1 = net.step(x, y, 1e-4)
    np.testing.assert_allclose(x1, x + 1e-4 * dx, rtol=0, atol=1e-14)
    np.testing.assert_allclose(y1, y + 1e-4 * dy, rtol=0, atol=1e-14)


def test_euler_is_less_accurate_than_rk4():
    p = table1()
    ref = rhythm(*run(p, dt=1 / 8000, duration=8.0), 1 / 8000, skip_s=4.0)["period_s"]
    rk4 = rhythm(*run(p, dt=1 / 240, duration=8.0), 1 / 240, skip_s=4.0)["period_s"]
    euler = rhythm(*run(p, dt=1 / 240, duration=8.0, integrator="euler"), 1 / 240, skip_s=4.0)["period_s"]
    assert abs(rk4 / ref - 1) < abs(euler / ref - 1)


def test_amplitude_ramp_rises_smoothly_from_zero():
    p = table1(ramp_s=2.0)
    net = cpg.HopfNetwork(p, gait_coupling("trot"))
    x, y = np.ones(4), np.ones(4)
    assert np.all(net.outputs(x, y, 0.0)[0] == 0.0)
    np.testing.assert_allclose(net.outputs(x, y, 1.0)[0], 0.5)
    np.testing.assert_allclose(net.outputs(x, y, 5.0)[1], 1.0)
    t = np.linspace(0, 2, 201)
    g = cpg.amplitude_ramp(t, 2.0)
    assert np.all(np.diff(g) >= 0) and g[0] == 0 and g[-1] == 1
    assert np.all(cpg.amplitude_ramp(t, 0.0) == 1.0)  # off by default: the paper


def test_normalize_makes_outputs_independent_of_mu():
    outs = []
    for mu in (0.5, 2.0):
        p = table1(gamma=0.0, mu=mu, normalize=True)
        xs, ys = run(p, duration=5.0)
        net = cpg.HopfNetwork(p, np.zeros((4, 4)))
        u, v = net.outputs(xs[-1000:], ys[-1000:], 5.0)
        outs.append(np.hypot(u, v))
    np.testing.assert_allclose(outs[0], 1.0, atol=0.02)
    np.testing.assert_allclose(outs[1], 1.0, atol=0.02)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("omega_swing", -2.0, "omega_swing must be > 0, got -2.0"),
        ("omega_stance", 0.0, "omega_stance must be > 0, got 0.0"),
        ("alpha", -1.0, "alpha must be > 0, got -1.0"),
        ("mu", 0.0, "mu must be > 0, got 0.0"),
        ("b", float("nan"), "b must be finite"),
        ("omega_scale", "six", "omega_scale must be a number, got 'six'"),
        ("gamma", -5.0, "gamma must be >= 0, got -5.0"),
        ("ramp_s", -1.0, "ramp_s must be >= 0, got -1.0"),
    ],
)
def test_bad_parameter_names_itself(field, value, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        table1(**{field: value})


def test_bad_state_and_step_are_rejected():
    net = cpg.HopfNetwork(table1(), gait_coupling("trot"))
    with pytest.raises(ValueError, match=r"x0 must have shape \(4,\)"):
        net.rollout(np.zeros(3), np.zeros(4), DT, 10)
    with pytest.raises(ValueError, match="dt must be > 0"):
        net.rollout(np.zeros(4), np.zeros(4), 0.0, 10)
    with pytest.raises(ValueError, match="integrator must be one of rk4, euler, got 'rk5'"):
        cpg.HopfNetwork(table1(), np.zeros((4, 4)), integrator="rk5")
