"""opencat.motion: the OpenCat ``L`` move rule, checked against numbers worked out by hand from the firmware.

``transform()`` (OpenCat and OpenCatEsp32 src/motion.h): steps = round(maxDiff / 2) with Arduino rounding (halves
away from zero), steps + 1 cosine-eased passes; 8 ms per pass on a BiBoard. So on a BiBoard a move of 0 deg takes
8 ms, 3-4 deg 24 ms, 5 deg 32 ms, 7-8 deg 40 ms.
"""

import math

import numpy as np
import pytest

from opencat import boards, motion

J = 16


def pose(**joints: float) -> np.ndarray:
    """A 16-joint pose, 0 deg except the named joints (j8=30 sets joint 8)."""
    a = np.zeros(J)
    for key, value in joints.items():
        a[int(key[1:])] = value
    return a


@pytest.mark.parametrize(
    ("delta", "passes", "biboard_ms"),
    [(0, 1, 8), (1, 2, 16), (2, 2, 16), (3, 3, 24), (4, 3, 24), (5, 4, 32), (6, 4, 32), (7, 5, 40), (8, 5, 40)],
)
def test_passes_and_biboard_time_follow_round_half_away(delta, passes, biboard_ms):
    prev, nxt = pose(j8=30), pose(j8=30 + delta)
    assert int(motion.move_passes(prev, nxt)) == passes
    assert float(motion.move_time_s(prev, nxt, motion.BIBOARD_MOVE)) == pytest.approx(biboard_ms / 1e3)
    assert float(motion.move_time_s(nxt, prev, motion.BIBOARD_MOVE)) == pytest.approx(
        biboard_ms / 1e3
    )  # either direction


def test_the_largest_change_of_any_joint_sets_the_move():
    prev = pose(j8=30, j12=30)
    nxt = pose(j8=31, j12=22, j2=-3)  # 1, 8 and 3 deg: the knee's 8 deg decides
    assert int(motion.move_passes(prev, nxt)) == 5
    assert float(motion.move_time_s(prev, nxt, motion.NYBOARD_MOVE)) == pytest.approx(5 * motion.NYBOARD_PASS_S)


def test_vectorised_over_frames_and_any_number_of_joints():
    rng = np.random.default_rng(3)
    a = rng.integers(-40, 40, size=(50, 8))
    b = rng.integers(-40, 40, size=(50, 8))
    one_by_one = [float(motion.move_time_s(x, y, motion.BIBOARD_MOVE)) for x, y in zip(a, b, strict=True)]
    np.testing.assert_allclose(motion.move_time_s(a, b, motion.BIBOARD_MOVE), one_by_one)
    by_hand = [(math.floor(np.max(np.abs(x - y)) / 2 + 0.5) + 1) * 0.008 for x, y in zip(a, b, strict=True)]
    np.testing.assert_allclose(one_by_one, by_hand)


def test_an_immediate_board_does_not_move_in_passes():
    assert float(motion.move_time_s(pose(), pose(j9=60), motion.IMMEDIATE)) == 0.0
    np.testing.assert_array_equal(motion.commanded_deg(pose(), pose(j9=60), 0.0, motion.IMMEDIATE), pose(j9=60))


def test_eased_targets_start_at_the_current_angles_and_end_at_the_target():
    prev, nxt = pose(j8=30, j12=10), pose(j8=38, j12=6)
    path = motion.eased_targets(prev, nxt)
    assert path.shape == (5, J)  # 8 deg: 4 steps, 5 passes
    np.testing.assert_allclose(path[0], prev)  # pass 0 re-writes the current angles
    np.testing.assert_allclose(path[-1], nxt)
    np.testing.assert_allclose(path[2], (prev + nxt) / 2)  # cos(pi/2) = 0: halfway at the middle pass
    assert np.all(np.diff(path[:, 8]) > 0) and np.all(np.diff(path[:, 12]) < 0)  # each joint moves one way
    np.testing.assert_allclose(path[1, 8], 38 + (1 + math.cos(math.pi / 4)) / 2 * -8)
    np.testing.assert_allclose(motion.eased_targets(prev, prev), prev[None, :])  # no change: one pass at the target


def test_commanded_angles_over_time_on_a_biboard():
    prev, nxt = pose(j8=30), pose(j8=38)
    path = motion.eased_targets(prev, nxt)
    t = boards.READ_DELAY_S + np.array([-0.0005, 0.0, 0.0085, 0.0165, 0.033, 0.5])
    got = motion.commanded_deg(prev, nxt, t, motion.BIBOARD_MOVE)
    assert got.shape == (6, J)
    np.testing.assert_allclose(got[0], prev)  # still reading the command
    np.testing.assert_allclose(got[1:5], path[[0, 1, 2, 4]])  # pass s is written at read + s x 8 ms
    np.testing.assert_allclose(got[5], nxt)


def test_a_still_gait_holds_the_planned_rate():
    frames = np.tile(pose(j8=30, j12=30), (100, 1))
    for board in (motion.NYBOARD_MOVE, motion.BIBOARD_MOVE, motion.IMMEDIATE):
        fc = motion.forecast_stream(frames, board, 50.0)
        assert fc.skipped == 0 and fc.rate_hz == pytest.approx(50.0)
        assert motion.sustained_rate_hz(frames, board, 50.0) == pytest.approx(50.0)


def test_a_gait_faster_than_the_board_skips_frames_to_keep_time():
    # 4 deg per 20 ms tick (200 deg/s): 3 passes x 8 ms + read + wire = 26.8 ms per frame on a BiBoard, so at most
    # 37 Hz; a frame sent T s after the last one moves 0.2 T deg/ms, which takes 10.8 ms + 0.8 T: T tends to 54 ms
    frames = np.array([pose(j8=80 - abs(4 * k % 160 - 80)) for k in range(200)])  # a triangle wave
    fc = motion.forecast_stream(frames, motion.BIBOARD_MOVE, 50.0)
    assert 1 / 0.054 - 1 < fc.rate_hz < 1 / 0.0268
    assert fc.skipped == 200 - len(fc.sent) > 0
    assert np.all(np.diff(fc.sent) >= 1)
    lag = fc.send_s - fc.sent / 50.0
    assert lag.min() >= 0 and fc.worst_lag_s < 0.020 + fc.frame_s.max()  # never more than a tick and a move behind
    # without the board's passes (patched firmware) the same gait holds 50 Hz
    assert motion.sustained_rate_hz(frames, motion.IMMEDIATE, 50.0) == pytest.approx(50.0)


def test_forecast_by_hand():
    # three frames at 10 Hz, 0 -> 10 -> 10 deg; BiBoard: frame time = wire + read + passes x 8 ms
    frames = np.array([pose(), pose(j8=10), pose(j8=10)])
    base = motion.BIBOARD_MOVE.wire_s + boards.READ_DELAY_S
    fc = motion.forecast_stream(frames, motion.BIBOARD_MOVE, 10.0, start_deg=pose())
    np.testing.assert_allclose(fc.frame_s, [base + 0.008, base + 6 * 0.008, base + 0.008])
    np.testing.assert_allclose(fc.send_s, [0.0, 0.1, 0.2])  # every move is shorter than 100 ms
    assert motion.BIBOARD_MOVE.wire_s == pytest.approx(21 * 10 / 115200)


def test_bad_inputs_name_what_was_expected():
    with pytest.raises(ValueError, match="board must be one of nyboard, biboard, immediate, got 'uno'"):
        motion.board_model("uno")
    with pytest.raises(ValueError, match="pass_s must be a finite number of seconds >= 0, got -0.001"):
        motion.BoardModel("x", pass_s=-0.001)
    with pytest.raises(ValueError, match="planned_rate_hz must be > 0"):
        motion.forecast_stream(np.zeros((3, J)), motion.BIBOARD_MOVE, 0.0)
    with pytest.raises(ValueError, match=r"non-empty \(frames, joints\) array, got shape \(16,\)"):
        motion.forecast_stream(np.zeros(J), motion.BIBOARD_MOVE, 50.0)
