"""The firmware's serial protocol (bittle.virtual.board) on its own clock, no pty: what each board reads, runs and
prints, checked against numbers read from the firmware sources (OpenCat src/io.h, src/reaction.h, src/skill.h;
OpenCatEsp32 src/moduleManager.h, src/reaction.h), not against the driver."""

import numpy as np
import pytest

from bittle.virtual.board import Board
from bittle.virtual.rules import Faults, Identity
from opencat import boards, motion
from opencat.boards import BYTE_S
from opencat.postures import posture

NYBOARD = Identity.of("Bittle", "N_250224")
BIBOARD = Identity.of("Bittle X", "B10_250712")


def frame(angles) -> bytes:
    return b"L" + bytes(a & 0xFF for a in angles) + b"~"


def lines(board: Board, t: float) -> list[str]:
    board.run(t)
    return [line for _, line in board.take_output(t)]


def after(board: Board, data: bytes, at: float = 0.0, until: float = 5.0) -> list[str]:
    board.feed(data, at)
    return lines(board, until)


def test_an_L_frame_is_read_at_the_baud_rate_and_echoed_after_the_models_frame_time():
    board = Board(NYBOARD)
    rest = posture("rest")
    target = rest.copy()
    target[8:12] = 65  # 10 deg from rest: round(10 / 2) + 1 = 6 passes
    board.feed(frame(target), 0.0)
    board.run(17 * BYTE_S)
    assert board.messages == []  # the terminator is still on the wire
    board.run(18 * BYTE_S)
    assert [m.token for m in board.messages] == ["L"] and board.messages[0].t == pytest.approx(18 * BYTE_S)
    done = float(
        motion.frame_time_s(rest, target, motion.NYBOARD_MOVE)
    )  # the dry run's own figure: wire, read delay, 6 passes
    assert done == pytest.approx(motion.NYBOARD_MOVE.wire_s + boards.READ_DELAY_S + 6 * motion.NYBOARD_PASS_S)
    assert lines(board, done - 1e-6) == []
    assert lines(board, done) == ["L"]
    np.testing.assert_array_equal(board.current, target)


def test_frames_queued_while_the_board_moves_are_read_as_one_and_bytes_past_the_uart_are_lost():
    board = Board(NYBOARD)
    start = posture("rest")
    frames = [start.copy() for _ in range(6)]
    for k, f in enumerate(frames):
        f[8:12] = 65 + k
    board.feed(frame(frames[0]), 0.0)
    board.run(0.003)
    board.feed(b"".join(frame(f) for f in frames[1:]), 0.003)  # 90 bytes while it moves
    out = lines(board, 1.0)
    ran = [m for m in board.messages if m.token == "L"]
    assert len(ran) == 2 and ran[1].frames == 3  # 64 bytes kept: three whole frames, read as one command
    assert list(np.array(list(ran[1].args[:16])).astype(np.int8)) == list(frames[1])  # the oldest ran
    assert board.counters.lost_bytes == 90 - 64 and board.counters.frames_merged == 2
    assert out == ["L", "L"]  # one echo per command


@pytest.mark.parametrize(("identity", "gap_ok"), [(NYBOARD, 0.004), (BIBOARD, 0.009)])
def test_a_gap_inside_a_frame_cuts_it_and_its_rest_is_read_as_commands(identity, gap_ok):
    target = posture("balance")
    target[8] = ord("G") - 256 if ord("G") > 127 else ord("G")  # the angle byte 71 reads as the token G
    data = frame(target)
    board = Board(identity, faults=Faults(gap_every_bytes=9, gap_s=0.050))  # 50 ms after the 9th byte
    board.feed(data, 0.0)
    lines(board, 2.0)
    tokens = [m.token for m in board.messages]
    assert tokens[0] == "L" and len(board.messages[0].args) == 8  # cut short after 8 angles
    assert tokens[1] == "G" and board.counters.frames_cut_short == 1  # the 9th angle became a token
    # a gap under the board's timeout does not cut it
    board = Board(identity, faults=Faults(gap_every_bytes=9, gap_s=gap_ok))
    board.feed(data, 0.0)
    lines(board, 2.0)
    assert [m.token for m in board.messages] == ["L"] and len(board.messages[0].args) == 16


def test_K_waits_200_ms_between_bytes_and_ends_at_the_tilde():
    gait = [2, 0, 0, 1, *([30] * 8), *([35] * 8)]  # a two-frame gait skill
    board = Board(NYBOARD)
    board.feed(b"K" + bytes(gait[:6]), 0.0)
    board.feed(bytes(gait[6:]) + b"~", 0.150)  # 150 ms later: within SERIAL_TIMEOUT_LONG
    out = lines(board, 1.0)
    assert [m.token for m in board.messages] == ["K"] and len(board.messages[0].args) == len(gait)
    assert out == ["k"]  # NyBoard: T_SKILL_DATA becomes T_SKILL before the echo
    board = Board(BIBOARD)
    assert after(board, b"K" + bytes(gait) + b"~") == ["K"]  # BiBoard: echoed as it came


def test_nyboard_over_long_line_prints_OVF_and_runs_kup():
    board = Board(NYBOARD)
    out = after(board, b"k" + b"x" * 600 + b"\n", until=3.0)
    assert out[:2] == ["OVF", "k"] and out[-1] == "k"  # OVF, the token, then kup's echo
    assert board.counters.overflows == 1 and [m.token for m in board.messages] == ["k"]
    assert board.messages[0].args == b"up"
    assert lines(board, 6.0) == []  # the rest of the line was dropped, not run as commands


def test_biboard_over_long_line_says_its_length():
    board = Board(BIBOARD)
    out = after(board, b"m" + b"1 " * 1400 + b"\n", until=5.0)
    assert out[0] == "Cmd Length: 2508OVFm" and out[-1] == "k"


def test_unknown_tokens_and_skills_are_answered_as_the_firmware_does():
    board = Board(NYBOARD)
    assert after(board, b"x\n") == ["x"]  # the default case: the token echoed
    assert after(board, b"kwkZ\n", 5.0, 6.0) == ["?wkZ", "k"]  # lookupAddressByName: key not found
    assert after(board, b"ksit\r\n", 6.0, 7.0) == ["?sit\r", "k"]  # the NyBoard keeps the \r
    board = Board(BIBOARD)
    assert after(board, b"ksit\r\n") == ["k"]  # the BiBoard strips line ends: a posture
    assert board.counters.unknown_skills == 0 and board.current[8] in range(42, 48)  # sit 45 +- the shift


def test_a_posture_gets_one_shift_on_all_joints_and_the_command_after_rest_turns_balance_on():
    board = Board(NYBOARD, seed=3)
    assert after(board, b"kbalance\n") == ["k"]
    shift = board.current - posture("balance")
    assert len(set(shift.tolist())) == 1 and -5 <= shift[0] <= 4
    assert after(board, b"d\n", 5.0, 10.0) == ["g", "d"] and not board.gyro_on
    assert after(board, b"j\n", 10.0, 11.0)[0] == "G" and board.gyro_on  # reaction(): G after a rest


def test_bytes_wait_while_the_board_boots():
    board = Board(NYBOARD, faults=Faults(banner_after_s=0.5))
    board.feed(b"?\n", 0.1)
    assert lines(board, 0.4) == []
    assert lines(board, 0.6) == ["k", "* Start *", "Bittle", "N_250224", "Ready!", "Bittle", "N_250224", "?"]
    assert board.messages[0].t >= 0.5  # read once it had booted


def test_a_right_turn_plays_the_left_table_mirrored_and_an_unknown_gait_is_named():
    from bittle.virtual.gaits import gait_lookup
    from opencat.skills import mirror

    board = Board(NYBOARD, gaits=gait_lookup("nyboard"))
    assert after(board, b"kwkR\n") == ["k"]  # echoed once the (motionless) move into the gait is done
    left = gait_lookup("nyboard")("wkL")
    np.testing.assert_array_equal(board.playing.frames, mirror(left.frames, (0, 0))[0])
    assert board.playing.name == "wkR"
    assert after(board, b"kwkX\n", 5.0, 6.0) == ["?wkX", "k"] and board.counters.unknown_skills == 1
