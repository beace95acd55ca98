"""Joint mapping, equations (4)-(5)."""

import numpy as np
import pytest
from support import table1, table1_mapping

import cpg


def test_knee_never_bends_below_base_for_non_positive_y():
    m = table1_mapping()
    y = np.linspace(-1.5, 0.0, 50)
    _, knee = cpg.joint_angles(np.zeros_like(y), y, m)
    np.testing.assert_array_equal(knee, m.knee_base)


def test_ranges_are_as_configured():
    m = cpg.MappingParams(hip_base=0.1, hip_range=0.4, knee_base=-0.5, knee_range=0.7)
    x = np.array([-1.0, 0.0, 1.0, 0.5])
    y = np.array([1.0, 0.5, -1.0, 0.0])
    hip, knee = cpg.joint_angles(x, y, m)
    np.testing.assert_allclose(hip, [0.1 - 0.4, 0.1, 0.5, 0.3])
    np.testing.assert_allclose(knee, [-0.5 - 0.7, -0.5 - 0.35, -0.5, -0.5])


def test_table1_defaults_over_a_limit_cycle():
    p = table1(gamma=0.0)
    net = cpg.HopfNetwork(p, np.zeros((4, 4)))
    xs, ys = net.rollout(*cpg.initial_state(0), 1 / 300, 1500)
    hip, knee = cpg.joint_angles(xs[-300:], ys[-300:], table1_mapping())
    assert hip.shape == knee.shape == (300, 4)
    np.testing.assert_allclose([hip.min(), hip.max()], [0.05, 0.55], atol=0.01)
    np.testing.assert_allclose([knee.min(), knee.max()], [-1.8, -0.8], atol=0.01)


def test_negative_range_is_rejected():
    with pytest.raises(ValueError, match="knee_range must be >= 0, got -1.0"):
        table1_mapping(knee_range=-1.0)
