"""The replay against a fake Bittle board on a pseudo-terminal: safe sequence, frames, rate, rest on every exit.

The fake board (tests/fake_board.py) is written from the OpenCat protocol notes and firmware facts, independently of
``bittle/``; tests/test_bittle_stream.py checks the firmware's own behaviour (pace, merging, gyro by version).
"""

import os
import select
import signal
import threading
import time
from dataclasses import dataclass

import numpy as np
import pytest
from fake_board import FakeBoard, angles_of
from support import BITTLE, SKIP_ALLOWANCE, replay, stall_meter
from support import FAST_LINK as FAST
from support import LOSSY_LINK as LOSSY

from bittle import cli
from bittle.config_file import load_config
from bittle.dry_run import read_dry_run
from bittle.link import BoardLink, HandshakeError, LinkTiming, open_port
from bittle.plan import make_plan
from bittle.replay import ReplaySession
from sweep import compose_config, trial_spec


@pytest.fixture(scope="module")
def limits():
    fw = trial_spec(compose_config(BITTLE)).robot.firmware
    lo = np.zeros(16, dtype=int)
    hi = np.zeros(16, dtype=int)
    for leg in fw.legs.values():
        lo[leg.hip_index], hi[leg.hip_index] = fw.hip_limits_deg
        lo[leg.knee_index], hi[leg.knee_index] = fw.knee_limits_deg
    return lo, hi


def one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------------------------------------- a full run
def test_full_run_safe_sequence_frames_rate_and_rest(bittle_config_file, limits, tmp_path, capsys):
    duration, rate = 2.0, 50.0
    sent: list[int] = []
    with FakeBoard() as board, stall_meter() as stalls:
        code = replay(
            bittle_config_file, board.port, "--duration", str(duration), "--rate", str(rate), on_tick=sent.append
        )
    out, err = capsys.readouterr()
    assert code == 0, out + err
    # it keeps the rate: a frame is skipped only when the machine stalled the replay past its time (none on an
    # idle machine; 56 of 100 were, once, beside other tests on 2 cores); a stream slow by itself (one that waited
    # a tick for each echo, say) would skip every other frame with no stall to explain it
    n = round(duration * rate)
    assert n - len(sent) <= stalls.frames_lost(rate) + SKIP_ALLOWANCE and sent[0] == 0, (n - len(sent), stalls)
    assert board.summary() == ["?", "k", "G", "V", f"L*{len(sent)}", "V", "d"]  # V: the IMU print on and off
    assert board.messages[1].args == b"balance"
    frames = board.frames()
    assert not any(m.gyro_on for m in frames)  # gyro balance was off before the first frame and stayed off
    lo, hi = limits
    for m in frames:
        a = np.array(angles_of(m))
        assert len(m.args) == 16 and np.all(a >= lo) and np.all(a <= hi), a
    assert board.gyro_on is False and board.after_rest  # ended resting
    # the board's own clock: frame k arrived k / rate after the first (a frame dropped by a stall keeps the others
    # on time): the planned rate within 5 % (a 45 Hz or 55 Hz stream fails)
    t = np.array([m.t for m in frames])
    period, _ = np.polyfit(sent, t, 1)  # a line through (frame index, arrival): one late arrival barely tilts it
    measured = 1 / period
    assert abs(measured - rate) / rate < 0.05, measured
    print(
        f"\nmeasured at the fake board: {measured:.2f} Hz over {len(t)} frames, jitter {np.diff(t).std() * 1e3:.2f} ms,"
        f" skipped {n - len(sent)}"
    )
    # the frames are the dry run's, byte for byte
    dry = tmp_path / "dry.txt"
    assert cli.main(["replay", str(bittle_config_file), "--dry-run", str(dry), "--duration", str(duration)]) == 0
    _, expected = read_dry_run(dry)
    np.testing.assert_array_equal(np.array([angles_of(m) for m in frames]), expected[sent])
    assert "board: Bittle, firmware N_250224 (NyBoard)" in out and "gyro balance off (G: echo g)" in out
    assert "missed 0" in out and "robot sent to rest (d)" in out
    assert all(m.frames == 1 for m in frames) and board.lost_bytes == 0  # one frame in flight


def test_no_ack_is_gone(bittle_config_file, capsys):
    # fire-and-forget streamed stale frames (the board merges queued frames and runs the oldest): refused
    with pytest.raises(SystemExit) as exc:
        cli.main(["replay", str(bittle_config_file), "--port", "/dev/null", "--no-ack"])
    assert exc.value.code == cli.EXIT_USAGE
    assert "unrecognized arguments: --no-ack" in capsys.readouterr().err


def test_gyro_found_off_is_toggled_twice_to_end_off(bittle_config_file):
    with FakeBoard(gyro_on=False) as board:
        assert replay(bittle_config_file, board.port, "--duration", "0.2") == 0
    assert board.summary()[:4] == ["?", "k", "G", "G"]
    assert not any(m.gyro_on for m in board.frames())


def test_a_second_replay_on_a_port_in_use_is_refused_and_sends_nothing(bittle_config_file, capsys):
    with FakeBoard() as board:
        first = open_port(board.port, FAST)  # the port as a replay under way holds it
        try:
            code = replay(bittle_config_file, board.port, "--duration", "0.2")
            first.write(b"?\n")  # the first one's line still works
            deadline = time.monotonic() + 5
            while board.tokens() != ["?"] and time.monotonic() < deadline:
                time.sleep(0.01)
        finally:
            first.close()
    assert code == cli.EXIT_FAULT and board.tokens() == ["?"]  # the second one sent nothing
    err = capsys.readouterr().err
    assert f"serial port {board.port} is in use by another program" in err and "Traceback" not in err, err


def test_a_board_that_resets_on_open_is_waited_for(bittle_config_file):
    timing = LinkTiming(boot_timeout_s=10.0, query_timeout_s=FAST.query_timeout_s)
    with FakeBoard(banner_after_s=0.3) as board:
        start = time.monotonic()
        link = BoardLink(open_port(board.port, timing), timing)
        with link:
            assert link.boot() is True
            info = link.handshake()
        query_t = board.messages[0].t
    assert (info.model, info.firmware, info.board) == ("Bittle", "N_250224", "nyboard")
    assert board.banner_t is not None and board.banner_t < query_t  # asked only once the board had booted
    assert query_t - start < timing.boot_timeout_s / 2  # asked at the banner (0.3 s), not after the boot timeout
    assert board.tokens() == ["?"]  # banner lines were flushed, nothing else sent, robot untouched


# ---------------------------------------------------------------------------------------------- rest on every exit
def test_interrupt_mid_stream_sends_rest(bittle_config_file, capsys):
    calls: list[int] = []

    def hook(i):
        calls.append(i)
        if i >= 25:
            raise KeyboardInterrupt

    with FakeBoard() as board:
        code = replay(bittle_config_file, board.port, "--duration", "5", on_tick=hook)
    assert code == cli.EXIT_INTERRUPTED
    n = len(calls) - 1  # the interrupted tick sent nothing
    assert board.summary() == ["?", "k", "G", "V", f"L*{n}", "V", "d"]
    line = one_line(capsys.readouterr().err)
    assert f"interrupted after {n} frames; robot sent to rest (d)" in line


def test_ctrl_c_signal_mid_stream_sends_rest(bittle_config_file, capsys):
    def ctrl_c(n_frames):
        if n_frames == 30:
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    with FakeBoard(on_frame=ctrl_c) as board:
        code = replay(bittle_config_file, board.port, "--duration", "5")
    assert code == cli.EXIT_INTERRUPTED
    summary = board.summary()
    assert summary[:3] == ["?", "k", "G"] and summary[-1] == "d"
    assert 30 <= len(board.frames()) <= 35  # stopped within a few ticks of the Ctrl-C
    assert "robot sent to rest (d)" in one_line(capsys.readouterr().err)


def test_port_closing_mid_stream_ends_with_one_line(bittle_config_file, capsys):
    with FakeBoard(close_after_frames=20) as board:
        code = replay(bittle_config_file, board.port, "--duration", "5")
    assert code == cli.EXIT_FAULT
    assert len(board.frames()) == 20
    line = one_line(capsys.readouterr().err)
    assert line.startswith("bittle: error:") and board.port in line and "after 20 frames" in line
    assert "rest (d) could not be sent" in line


def test_a_board_that_stops_echoing_is_rested_after_the_silence_limit(bittle_config_file, capsys):
    sent_at: list[float] = []
    with FakeBoard(echo_frames=False) as board:
        code = replay(
            bittle_config_file,
            board.port,
            "--duration",
            "5",
            on_tick=lambda _i: sent_at.append(time.monotonic()),
            timing=LOSSY,
        )
        stopped = time.monotonic()
    assert code == cli.EXIT_FAULT
    line = one_line(capsys.readouterr().err)
    assert "not listening" in line and "silence limit 0.8 s" in line and "robot sent to rest (d)" in line
    # one echo timeout (0.3 s) per frame, stopped at the silence limit: frames at 0, 0.3, 0.6 s
    assert len(board.frames()) == len(sent_at) == 3
    assert sent_at[-1] - sent_at[0] < LOSSY.silence_limit_s  # no frame sent once the limit had passed
    # stopped at the limit (0.8 s), then rested: not at the first missed echo, nor after the 5 s run (a loaded
    # machine may add its stalls to the rest's round trip)
    assert LOSSY.silence_limit_s - 0.05 < stopped - sent_at[0] < LOSSY.silence_limit_s + LOSSY.rest_timeout_s + 1.0
    assert board.tokens()[-1] == "d"


# ---------------------------------------------------------------------------------------------- refusals
def test_no_reply_to_query_refuses_and_sends_nothing_else(bittle_config_file, capsys):
    with FakeBoard(answer_query=False) as board:
        code = replay(bittle_config_file, board.port, timing=LOSSY)
    assert code == cli.EXIT_FAULT
    assert board.tokens() == ["?", "?"]  # two tries, then nothing: no stand, no rest, robot untouched
    line = one_line(capsys.readouterr().err)
    assert "no reply to '?'" in line and board.port in line and "robot untouched" in line


def test_another_model_is_refused(bittle_config_file, capsys):
    with FakeBoard(model="Nybble") as board:
        assert replay(bittle_config_file, board.port) == cli.EXIT_FAULT
    assert board.tokens() == ["?"]
    assert "reports model 'Nybble'" in one_line(capsys.readouterr().err)


def test_handshake_error_from_the_link_api():
    with FakeBoard(answer_query=False) as board, BoardLink(open_port(board.port, LOSSY), LOSSY) as link:
        with pytest.raises(HandshakeError, match="no reply"):
            link.handshake()
        assert not link.engaged


def test_missing_port_names_it_and_lists_the_ports_found(bittle_config_file, capsys, monkeypatch):
    @dataclass
    class Port:
        device: str
        description: str = "USB Serial"

    monkeypatch.setattr("bittle.link.list_ports.comports", lambda: [Port("/dev/ttyUSB7"), Port("/dev/ttyS0")])
    code = replay(bittle_config_file, "/dev/ttyBITTLE_NOT_HERE")
    assert code == cli.EXIT_FAULT
    line = one_line(capsys.readouterr().err)
    assert "serial port /dev/ttyBITTLE_NOT_HERE not found" in line
    assert "ports found: /dev/ttyS0, /dev/ttyUSB7" in line and "robot untouched" in line


def test_a_file_given_as_the_port_is_named_as_not_a_serial_port(bittle_config_file, tmp_path, capsys):
    log = tmp_path / "virtual.out"  # say, the virtual Bittle's output file instead of the port it printed
    log.write_text("/dev/pts/3\n")
    assert replay(bittle_config_file, str(log)) == cli.EXIT_FAULT
    line = one_line(capsys.readouterr().err)
    assert f"{log} is a regular file, not a serial port" in line and "robot untouched" in line


def test_list_ports_gives_a_hint(capsys, monkeypatch):
    monkeypatch.setattr("bittle.link.list_ports.comports", lambda: [])
    assert cli.main(["replay", "--list-ports"]) == 0
    out = capsys.readouterr().out
    assert "no serial ports found" in out and "hint:" in out


def test_clamp_refusal_happens_before_the_port_opens(config_file, capsys):
    cfg = config_file([*BITTLE, "mapping.knee_range=2.5"], name="wide.yaml")
    # a port nobody reads: any byte the replay wrote would wait there (a board on it would run it)
    master, slave = os.openpty()
    try:
        assert replay(cfg, os.ttyname(slave)) == cli.EXIT_USAGE
        assert select.select([master], [], [], 0)[0] == [], "bytes were sent before the refusal"
    finally:
        os.close(master)
        os.close(slave)
    assert "knee" in one_line(capsys.readouterr().err)
    # and no port was opened first: one that does not exist is not what it complains of
    assert replay(cfg, "/dev/ttyBITTLE_NOT_HERE") == cli.EXIT_USAGE
    line = one_line(capsys.readouterr().err)
    assert "knee" in line and "not found" not in line


# ---------------------------------------------------------------------------------------------- poses
def test_pose_balance_sends_the_descriptions_balance_and_leaves_it_standing(capsys):
    with FakeBoard() as board:
        assert cli.main(["pose", "balance", "--port", board.port], timing=FAST) == 0
    assert board.tokens() == ["?", "k", "L"]
    assert angles_of(board.frames()[0]) == [0] * 8 + [30] * 8
    assert "at most the firmware's random posture shift of 5 deg" in capsys.readouterr().out


def test_pose_rest_sends_d_once():
    with FakeBoard() as board:
        assert cli.main(["pose", "rest", "--port", board.port], timing=FAST) == 0
    assert board.tokens() == ["?", "d"]


def test_a_stalled_tick_drops_stale_frames_and_sends_each_for_its_own_time(bittle_config_file, tmp_path):
    sent: list[int] = []

    def slow(i):
        sent.append(i)
        if i == 10:
            time.sleep(0.065)  # a stall of three 20 ms periods

    plan = make_plan(load_config(bittle_config_file), rate_hz=50.0, duration_s=1.0)
    with FakeBoard() as board:
        report = ReplaySession(plan, board.port, timing=FAST, out=lambda _s: None, on_tick=slow).run()
    assert report.skipped >= 2 and report.frames_sent == 50 - report.skipped == len(sent)
    assert 10 in sent and 11 not in sent and 12 not in sent  # due during the stall: dropped, not sent late
    dry = tmp_path / "dry.txt"
    assert cli.main(["replay", str(bittle_config_file), "--dry-run", str(dry), "--duration", "1"]) == 0
    _, expected = read_dry_run(dry)
    np.testing.assert_array_equal(np.array([angles_of(m) for m in board.frames()]), expected[sent])


def test_an_unexpected_error_still_rests_the_robot(bittle_config_file, capsys):
    calls: list[int] = []

    def bug(i):
        calls.append(i)
        if i >= 5:
            raise RuntimeError("a bug in the loop")

    with FakeBoard() as board:
        code = replay(bittle_config_file, board.port, "--duration", "2", on_tick=bug)
    assert code == cli.EXIT_FAULT
    assert board.summary() == ["?", "k", "G", "V", f"L*{len(calls) - 1}", "V", "d"]
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == (
        "bittle: error: unexpected RuntimeError: a bug in the loop; robot sent to rest (d)"
    )
