"""Gaits from the coupling matrices of Figure 3: measured phase lags, stability, recovery from a kick."""

import numpy as np
import pytest
from support import gait_coupling, table1

import cpg
from cpg.signals import circular_distance, rhythm
from sweep.config.compose import options

DT = 1 / 300
# Expected lags against LF, leg order LF, RF, LH, RH (cycles).
EXPECTED = {
    "trot": [0.0, 0.5, 0.5, 0.0],
    "pace": [0.0, 0.5, 0.0, 0.5],
    "bound": [0.0, 0.0, 0.5, 0.5],
}


def lags_after(gait, seed, w_stance=4.0, w_swing=2.0, duration=15.0, skip=8.0):
    p = table1(omega_stance=w_stance, omega_swing=w_swing)
    net = cpg.HopfNetwork(p, gait_coupling(gait))
    xs, ys = net.rollout(*cpg.initial_state(seed), DT, int(duration / DT))
    return rhythm(xs, ys, DT, skip_s=skip)


@pytest.mark.parametrize("gait", sorted(EXPECTED))
@pytest.mark.parametrize(("seed", "w"), [(0, (4.0, 2.0)), (1, (3.0, 3.0)), (2, (2.5, 4.5))])
def test_named_gaits_lock_to_their_phase_pattern(gait, seed, w):
    rh = lags_after(gait, seed, *w)
    assert np.max(circular_distance(rh["lags"], EXPECTED[gait])) < 0.02, rh["lags"]
    assert rh["period_spread"] < 0.01


def test_walk_matrix_is_stable_and_its_lags_are_what_the_readme_reports():
    """Figure 3(d) gives a four-beat diagonal-sequence walk from most starts (LF, RH, RF, LH a quarter apart)."""
    seen = []
    for seed in range(8):
        early = lags_after("walk", seed, duration=12.0, skip=6.0)
        late = lags_after("walk", seed, duration=30.0, skip=24.0)
        assert late["period_spread"] < 0.01
        assert np.max(circular_distance(early["lags"], late["lags"])) < 0.01  # locked: it is a stable rhythm
        seen.append(late["lags"])
    four_beat = [np.max(circular_distance(lag, [0.0, 0.5, 0.75, 0.25])) < 0.02 for lag in seen]
    assert sum(four_beat) >= 6, seen


@pytest.mark.parametrize("gait", ["trot", "pace", "bound", "walk"])
def test_a_large_kick_returns_to_the_same_gait_within_a_few_cycles(gait):
    p = table1()
    net = cpg.HopfNetwork(p, gait_coupling(gait))
    x, y = net.step(*cpg.initial_state(0), DT, int(10 / DT))
    before = rhythm(*net.rollout(x, y, DT, int(3 / DT)), DT)
    x, y = x.copy(), y.copy()
    x[1], y[1] = -1.8 * x[1] + 0.5, -2.0 * y[1]  # kick RF far off its orbit
    xs, ys = net.rollout(x, y, DT, int(6 / DT))
    after = rhythm(xs, ys, DT, skip_s=5 * before["period_s"])  # judged from the fifth cycle on
    assert np.max(circular_distance(after["lags"], before["lags"])) < 0.02, (before["lags"], after["lags"])
    assert after["radius_mean"] == pytest.approx(before["radius_mean"], rel=0.02)


def test_gait_files_are_all_loadable():
    assert {"trot", "pace", "bound", "walk"} <= set(options("gait"))
    for name in options("gait"):
        K = gait_coupling(name)
        assert K.shape == (4, 4) and np.all(np.diag(K) == 0)


def test_trot_matrix_is_figure_3a():
    np.testing.assert_array_equal(
        gait_coupling("trot"), [[0, -1, -1, 1], [-1, 0, 1, -1], [-1, 1, 0, -1], [1, -1, -1, 0]]
    )


def test_a_bad_gait_file_is_rejected_naming_the_file(tmp_path):
    (tmp_path / "gait").mkdir()
    (tmp_path / "gait" / "three.yaml").write_text("coupling: [[0, 1, 1], [1, 0, 1], [1, 1, 0]]\n")
    (tmp_path / "gait" / "selfish.yaml").write_text(
        "coupling:\n  - [1, -1, -1, 1]\n  - [-1, 0, 1, -1]\n  - [-1, 1, 0, -1]\n  - [1, -1, -1, 0]\n"
    )
    (tmp_path / "gait" / "nokey.yaml").write_text("matrix: []\n")
    with pytest.raises(ValueError, match=r"three\.yaml: coupling must be a 4x4 matrix .* got shape \(3, 3\)"):
        gait_coupling("three", tmp_path)
    with pytest.raises(ValueError, match=r"selfish\.yaml: coupling diagonal must be zero"):
        gait_coupling("selfish", tmp_path)
    with pytest.raises(ValueError, match=r"nokey\.yaml: expected a key 'coupling'"):
        gait_coupling("nokey", tmp_path)
    with pytest.raises(ValueError, match=r"gait 'gallop' not found: .*known gaits: nokey, selfish, three"):
        gait_coupling("gallop", tmp_path)


def test_a_user_can_add_a_gait_by_adding_a_file(tmp_path):
    (tmp_path / "gait").mkdir()
    (tmp_path / "gait" / "pronk.yaml").write_text(
        "coupling:\n  - [0, 1, 1, 1]\n  - [1, 0, 1, 1]\n  - [1, 1, 0, 1]\n  - [1, 1, 1, 0]\n"
    )
    K = gait_coupling("pronk", tmp_path)
    net = cpg.HopfNetwork(table1(), K)
    xs, ys = net.rollout(*cpg.initial_state(0), DT, int(10 / DT))
    assert np.max(circular_distance(rhythm(xs, ys, DT, skip_s=5)["lags"], [0, 0, 0, 0])) < 0.02
