"""How a board plays a gait skill (opencat.gait, opencat.balance, opencat.skills), each rule checked against the
firmware source it comes from, with no physics."""

import math

import numpy as np
import pytest

from opencat.balance import BIBOARD_BALANCE, NYBOARD_BALANCE, adjust, deviation
from opencat.gait import SkillPace, SkillPlayer
from opencat.motion import eased_targets
from opencat.postures import posture_shift
from opencat.skills import check_fits, max_frames, mirror, skill_array

TABLE = np.array([[10 * k + j for j in range(8)] for k in range(5)], dtype=float)  # 5 frames, all distinct


def play(player: SkillPlayer, until_s: float, dt: float = 0.0001, attitude=None) -> list[tuple[float, np.ndarray]]:
    """Every write of ``player`` up to ``until_s``, stepped at ``dt`` like the physics."""
    out = []
    for i in range(int(round(until_s / dt)) + 1):
        t = i * dt
        w = player.advance(t, attitude)
        if w is not None:
            out.append((t, w.copy()))
    return out


def test_a_biboard_writes_whole_frames_unsmoothed_at_delay_short_plus_run_delay_plus_its_loop():
    pace = SkillPace("biboard", loop_ms=1.0)
    player = SkillPlayer(TABLE, pace, start_deg=TABLE[0])  # already at frame 0: a one-pass move into the gait
    assert player.transform_s == pytest.approx(0.004)  # one pass of transform(), then delay((16 - 8) / 2) = 4 ms
    writes = play(player, 0.004 + 6 * 0.012 - 0.0005)
    gait = [(t, w) for t, w in writes if t >= player.transform_s - 1e-9]
    times = np.array([t for t, _ in gait])
    np.testing.assert_allclose(np.diff(times), 0.012, atol=1e-4)  # 3 + 8 ms delay + 1 ms of loop per frame
    for k, (_, w) in enumerate(gait):
        np.testing.assert_array_equal(w, TABLE[k % 5])  # the table's own angles: no easing between frames
    assert pace.cycle_s(48) == pytest.approx(0.576)  # BiBoard trF: 48 frames x (11 ms + 1 ms)
    assert SkillPace("biboard", loop_ms=1.0, run_delay_ms=2.0).frame_s == pytest.approx(0.006)  # `.` speeds it up


def test_a_nyboard_writes_one_joint_per_loop_pass_and_advances_after_the_last_walking_joint():
    pace = SkillPace("nyboard", pass_ms=2.5)
    player = SkillPlayer(TABLE, pace, start_deg=TABLE[0])
    writes = play(player, player.transform_s + 2 * 12 * 0.0025 - 0.0001)
    gait = [w for t, w in writes if t >= player.transform_s - 1e-9]
    # passes 0-3 write the head and tail joints (not the legs); passes 4-11 joints 8..15, one each
    previous = TABLE[0]
    changed = []
    for w in gait:
        diff = np.flatnonzero(w != previous)
        assert len(diff) <= 1  # never two joints in one pass
        changed.extend(diff.tolist())
        previous = w
    assert changed == list(range(8))  # frame 1's joints in order 8..15 (frame 0 rewrote what was there)
    np.testing.assert_array_equal(previous, TABLE[1])
    assert pace.frame_s == pytest.approx(0.030)  # 12 passes x 2.5 ms
    assert pace.cycle_s(21) == pytest.approx(0.63)  # NyBoard trF: 21 frames


def test_the_move_into_the_gait_is_eased_from_where_the_board_is():
    start = np.full(8, 30.0)
    path = eased_targets(start, TABLE[0], 1.0)
    assert len(path) == 30 + 1  # BiBoard: round(maxDiff / 1) = 30 steps (maxDiff: 30 - 0 on joint 8), steps + 1
    np.testing.assert_array_equal(path[0], start)
    np.testing.assert_array_equal(path[-1], TABLE[0])
    assert len(eased_targets(start, TABLE[0], 2.0)) == 16  # NyBoard: loadFrame's transformSpeed 2
    bi = SkillPlayer(TABLE, SkillPace("biboard"), start)
    assert bi.transform_s == pytest.approx(len(path) * 0.004)
    assert not bi.in_gait and play(bi, bi.transform_s)[-1][1].tolist() == TABLE[0].tolist()


def test_balance_corrections_level_the_body_with_each_boards_coefficients_and_damper():
    # joints 8..15: shoulders LF, RF, RB, LB, knees LF, RF, RB, LB; pitch > 0 nose up, roll > 0 left side up
    nose_up = deviation((0.0, 13.0), (0, 0))
    assert nose_up == (0.0, 10.0)  # less the 3 deg pitch tolerance
    knees = [adjust(BIBOARD_BALANCE, j, nose_up, 0.0) for j in (12, 13, 14, 15)]
    assert knees[0] < 0 and knees[1] < 0 and knees[2] > 0 and knees[3] > 0  # fold the front, extend the back
    ideal = math.radians(37.5 * 10)  # lPF -75 x -0.5 x 10 deg x pi/180 = 6.5 deg: the damper holds it to 5
    assert knees[2] == pytest.approx(min(5.0, ideal))
    left_up = deviation((7.0, 0.0), (0, 0))  # 2 deg past the roll tolerance
    lf, rf = adjust(BIBOARD_BALANCE, 12, left_up, 0.0), adjust(BIBOARD_BALANCE, 13, left_up, 0.0)
    assert lf < rf < 0  # both knees fold (|roll|), the high (left) side twice as much (LEFT_RIGHT_FACTOR 2)
    assert rf == pytest.approx(math.radians(-75 * 2 * 0.5)) and lf == pytest.approx(2 * rf)  # x POSTURE_WALKING 0.5
    assert adjust(NYBOARD_BALANCE, 12, left_up, 0.0) / adjust(NYBOARD_BALANCE, 13, left_up, 0.0) == pytest.approx(1.2)
    assert deviation((4.0, 2.0), (0, 0)) == (0.0, 0.0)  # within the level tolerance (5, 3): no correction
    current = 0.0
    for _ in range(10):  # a gait's pitch is cut off at 15 deg: 50 x 15 x pi/180 = 13.1 deg on a shoulder
        current = adjust(BIBOARD_BALANCE, 8, deviation((0.0, -40.0), (0, 0)), current)
    assert current == pytest.approx(math.radians(50 * 15))
    for _ in range(10):  # a posture's at 45: the BiBoard then caps a front joint's correction at 15 deg
        current = adjust(BIBOARD_BALANCE, 8, deviation((0.0, -40.0), (0, 0)), current, gait=False)
    assert current == pytest.approx(15.0)


def test_balance_on_a_biboard_shortens_the_delay_when_the_body_is_tilted_at_all():
    """``int(runDelay - tilt / 20)`` truncates: any tilt takes 1 ms off the 8 (OpenCatEsp32 src/reaction.h)."""
    on = SkillPlayer(TABLE, SkillPace("biboard", loop_ms=1.0, balance=True), TABLE[0])
    writes = play(on, on.transform_s + 5 * 0.011, attitude=lambda: (0.5, -0.2))
    times = np.array([t for t, _ in writes if t >= on.transform_s - 1e-9])
    np.testing.assert_allclose(np.diff(times), 0.011, atol=1e-4)
    calls = []
    off = SkillPlayer(TABLE, SkillPace("biboard", loop_ms=1.0, balance=False), TABLE[0])
    play(off, 0.05, attitude=lambda: calls.append(1) or (0.5, -0.2))
    assert calls == []  # balance off: the IMU is not read for the gait


def test_skill_arrays_take_angle_ratio_two_past_125_and_must_fit_the_boards_buffer():
    array, ratio = skill_array(TABLE)
    assert ratio == 1 and array[:4] == [5, 0, 0, 1] and len(array) == 4 + 40
    big, ratio = skill_array(np.vstack([TABLE, np.full((1, 8), 130.0)]))
    assert ratio == 2 and big[3] == 2 and max(big[4:]) == 65
    check_fits(skill_array(np.zeros((57, 8)))[0], "nyboard")  # 4 + 456 + '~' = 461 <= 467
    with pytest.raises(ValueError, match=r"58 frames takes 469 bytes .* nyboard's command buffer of 467 bytes"):
        check_fits(skill_array(np.zeros((58, 8)))[0], "nyboard")
    check_fits(skill_array(np.zeros((125, 8)))[0], "biboard")  # the BiBoard's buffer holds 312, but:
    with pytest.raises(ValueError, match=r"126 frames is over the firmware's 125 \(its period is an int8"):
        check_fits(skill_array(np.zeros((126, 8)))[0], "biboard")
    assert max_frames("nyboard") == 57 and max_frames("biboard") == 125


def test_postures_get_each_boards_random_shift():
    rng = np.random.default_rng(0)
    ny = {posture_shift("nyboard", rng) for _ in range(3000)}
    bi = {posture_shift("biboard", rng) for _ in range(3000)}
    assert min(ny) == pytest.approx(-5.0) and max(ny) == pytest.approx(4.9)  # random() % 100 / 10.0 - 5
    assert bi == {-3.0, -2.0, -1.0, 0.0, 1.0, 2.0}  # int8_t(esp_random() % 60 / 10.0 - 3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"board": "immediate"}, "board must be one of biboard, nyboard"),
        ({"board": "biboard", "loop_ms": -1.0}, "SkillPace.loop_ms must be a finite number of ms >= 0"),
        ({"board": "nyboard", "pass_ms": math.nan}, "SkillPace.pass_ms must be a finite"),
        ({"board": "biboard", "run_delay_ms": math.inf}, "SkillPace.run_delay_ms must be a finite"),
    ],
)
def test_a_pace_that_cannot_be_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SkillPace(**kwargs)


def test_the_nyboards_coefficients_are_its_eeprom_int8s_and_it_recomputes_every_third_frame():
    # 0.5 x lPF = 22.5 is stored as (int8_t)round(22.5) = 23 (OpenCat src/skill.h); uRF 60, uPF 30, lRF -90
    assert NYBOARD_BALANCE.coefficients[4] == (-90.0, 23.0) and NYBOARD_BALANCE.coefficients[6] == (-90.0, -23.0)
    assert NYBOARD_BALANCE.coefficients[0] == (60.0, 30.0) and NYBOARD_BALANCE.imu_skip == 3
    assert adjust(NYBOARD_BALANCE, 14, (0.0, 1.0), 0.0) == pytest.approx(math.radians(23.0))
    tilt = {"pitch": 20.0}
    player = SkillPlayer(TABLE, SkillPace("nyboard", pass_ms=2.5, balance=True), TABLE[0])
    seen = []
    for i in range(int((player.transform_s + 4 * 0.030) / 0.0005)):
        player.advance(i * 0.0005, lambda: (0.0, tilt["pitch"]))
        seen.append((player.frame, player.correction[0]))
        tilt["pitch"] = -20.0 if player.frame >= 1 else 20.0  # the body tips the other way from frame 1 on
    by_frame = {}
    for frame, c in seen:
        by_frame.setdefault(frame, set()).add(round(c, 6))
    assert len(by_frame[1]) == 1 and len(by_frame[2]) == 1  # frames 1 and 2 keep frame 0's correction (no recompute)
    assert by_frame[3] != by_frame[2]  # frame 3 (3 % 3 == 0) recomputes it from the new tilt


def test_the_move_into_the_gait_writes_its_passes_at_their_times():
    start = np.full(8, 30.0)
    path = eased_targets(start, TABLE[0], 1.0)
    bi = SkillPlayer(TABLE, SkillPace("biboard"), start)
    writes = play(bi, bi.transform_s - 1e-4)
    assert len(writes) == len(path)
    for s, (t, w) in enumerate(writes):
        assert t == pytest.approx(s * 0.004, abs=2e-4)  # pass s at s x 4 ms
        np.testing.assert_allclose(w, path[s])


def test_with_balance_on_a_biboards_frame_is_11_ms_and_a_mirror_swaps_left_for_right():
    assert SkillPace("biboard", balance=True).frame_s == pytest.approx(0.011)
    assert SkillPace("biboard", balance=False).frame_s == pytest.approx(0.012)
    assert SkillPace("nyboard", balance=True).frame_s == pytest.approx(0.030)
    frames, rp = mirror(TABLE, (2, 3))
    np.testing.assert_array_equal(frames[0], [1, 0, 3, 2, 5, 4, 7, 6])  # LF<->RF, RB<->LB, shoulders and knees
    assert rp == (-2, 3)
    with pytest.raises(ValueError, match=r"pass_ms must be > 0"):
        SkillPace("nyboard", pass_ms=0.0)
    with pytest.raises(ValueError, match=r"run_delay_ms must be a whole number"):
        SkillPace("biboard", run_delay_ms=7.5)
