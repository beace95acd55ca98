"""The replay against a fake board that behaves as the OpenCat firmware does (tests/fake_board.py, from the notes).

One test group per concern: gyro balance by firmware version, the board's pace, one frame in flight, a
lost echo, a late boot banner, the model check, one write per frame, version strings without ``_``.
"""

import numpy as np
import pytest
from fake_board import FakeBoard, angles_of
from support import FAST_LINK as FAST
from support import LOSSY_LINK as LOSSY
from support import SKIP_ALLOWANCE, replay, stall_meter, wait_until

from bittle import cli
from bittle.config_file import load_config
from bittle.dry_run import read_dry_run
from bittle.link import BoardLink, is_bluetooth_port, open_port
from bittle.plan import balance_degrees, make_plan
from bittle.replay import ReplaySession
from opencat import motion, protocol
from opencat.postures import posture

QUIET = lambda _s: None  # noqa: E731


@pytest.fixture(scope="module")
def dry(bittle_config_file, tmp_path_factory):
    """(t, angles) of the 2 s dry run at 50 Hz."""
    path = tmp_path_factory.mktemp("dry") / "dry.txt"
    assert cli.main(["replay", str(bittle_config_file), "--dry-run", str(path), "--duration", "2"]) == 0
    return read_dry_run(path)


def last_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert "Traceback" not in err
    return lines[-1]


# ---------------------------------------------------------------------------------------------- 1. gyro by version
@pytest.mark.parametrize("version", ["B10_241013", "B02_240101"])
def test_biboard_before_241101_toggles_G_because_gb_there_only_toggles_fineness(bittle_config_file, version):
    with FakeBoard(model="Bittle X", version=version) as board:
        assert replay(bittle_config_file, board.port, "--duration", "0.3") == 0
    assert board.summary()[:3] == ["?", "k", "G"] and "g" not in board.tokens()
    assert board.frames() and not any(m.gyro_on for m in board.frames())


@pytest.mark.parametrize("version", ["B10_241101", "B10_250712"])
def test_biboard_from_241101_sends_gb_and_reads_the_gyro_state_line(bittle_config_file, version, capsys):
    with FakeBoard(model="Bittle X", version=version) as board:
        assert replay(bittle_config_file, board.port, "--duration", "0.3") == 0
    assert board.summary()[:3] == ["?", "k", "g"] and board.messages[2].args == b"b?"
    assert not any(m.gyro_on for m in board.frames())
    assert "gyro balance off (gb?: Gyro state Balance-0)" in capsys.readouterr().out


def test_the_old_bug_would_fail_this_check(bittle_config_file):
    # what the driver used to do on a B10_241013 (gb, trusting the echo g) leaves balance on: the check can fail
    with (
        FakeBoard(model="Bittle X", version="B10_241013") as board,
        BoardLink(open_port(board.port, FAST), FAST) as link,
    ):
        link.handshake()
        assert link.command(protocol.ascii_command("g", "b"), FAST.echo_timeout_s, "gb") == []  # echo g came...
        wait_until(board.settled, 5, "the board to have run gb")
        assert board.gyro_on  # ...and balance is still on


def test_balance_that_stays_on_stops_before_the_first_frame(bittle_config_file, capsys):
    with FakeBoard(model="Bittle X", version="B10_250712", gb_ignored=True) as board:
        code = replay(bittle_config_file, board.port)
    assert code == cli.EXIT_FAULT
    assert board.frames() == [] and board.tokens()[-1] == "d"
    line = last_line(capsys.readouterr().err)
    assert "gyro balance still on after gb?" in line and "Balance-1" in line and "robot sent to rest (d)" in line


def test_nyboard_firmware_without_G_is_refused_with_the_robot_untouched(bittle_config_file, capsys):
    with FakeBoard(version="N230224") as board:
        code = replay(bittle_config_file, board.port)
    assert code == cli.EXIT_FAULT and board.tokens() == ["?"]
    line = last_line(capsys.readouterr().err)
    assert "N230224 predates the G gyro-balance toggle" in line and "robot untouched" in line


# ---------------------------------------------------------------------------------------------- 2. the board's pace
def test_dry_run_predicts_the_sustained_rate_of_each_board(bittle_config_file, dry, tmp_path, capsys):
    assert cli.main(["replay", str(bittle_config_file), "--dry-run", str(tmp_path / "d.txt"), "--duration", "2"]) == 0
    out = capsys.readouterr().out
    _, angles = dry
    start = balance_degrees(make_plan(load_config(bittle_config_file), 50.0, 2.0).firmware)
    for name, model in (("NyBoard", motion.NYBOARD_MOVE), ("BiBoard", motion.BIBOARD_MOVE)):
        rate = motion.sustained_rate_hz(angles, model, 50.0, start_deg=start)
        assert f"{name}: sustains about {rate:.1f} Hz of the planned 50 Hz" in out
    assert (
        motion.sustained_rate_hz(angles, motion.BIBOARD_MOVE, 50.0, start_deg=start) < 40
    )  # this gait cannot be held there


def test_a_live_run_says_the_pace_before_opening_the_port(bittle_config_file, capsys):
    with FakeBoard(version="N_250224") as board:
        assert replay(bittle_config_file, board.port, "--duration", "0.2") == 0
    out = capsys.readouterr().out
    assert out.index("BiBoard: sustains about") < out.index(f"opened {board.port}")
    assert "predicted pace on this board: NyBoard: sustains about" in out


def test_on_a_biboard_the_stream_runs_at_the_boards_pace_and_keeps_each_frame_at_its_time(bittle_config_file, dry):
    plan = make_plan(load_config(bittle_config_file), rate_hz=50.0, duration_s=2.0)
    sent: list[int] = []
    with (
        FakeBoard(model="Bittle X", version="B10_250712", pass_s=motion.BIBOARD_PASS_S) as board,
        stall_meter() as stalls,
    ):
        report = ReplaySession(plan, board.port, timing=FAST, out=QUIET, on_tick=sent.append).run()
    _, angles = dry
    # every frame that ran is the dry run's frame for the time it was sent at, and ran alone
    np.testing.assert_array_equal(np.array([angles_of(m) for m in board.frames()]), angles[sent])
    assert all(m.frames == 1 for m in board.frames()) and report.echo_misses == 0
    assert report.frames_sent + report.skipped == 100 and report.skipped > 10  # 2 s: still ramping in
    # the board's pace: as predicted (the pty adds a little), well under the planned 50 Hz
    assert report.predicted_hz is not None and report.predicted_hz < 40
    # never faster than the board's pace; slower by the pty, and by the frames a loaded host's measured stalls
    # cost (a loose bound: the exact pace is the prediction's, tested without a clock in test_firmware_model.py)
    assert report.achieved_hz < 1.05 * report.predicted_hz, report.summary()
    span = report.last_send_s - report.first_send_s
    pace = (report.frames_sent - 1 + stalls.frames_lost(report.predicted_hz)) / span
    assert pace > 0.5 * report.predicted_hz, (report.summary(), stalls)
    # never more than a tick and the longest move behind, and what a loaded machine stalls (0.1 s, and the longest
    # stall measured): a stream that sent late frames instead of skipping them would end behind by the frames it
    # skips, 20 or more (0.4 s)
    assert report.max_lag_s < 0.020 + max(board.move_s) + 0.1 + stalls.longest_s, (report.max_lag_s, stalls)
    assert report.behind and "could not hold 50 Hz" in report.summary()


# ---------------------------------------------------------------------------------------------- 3. one frame in flight
def test_the_fake_board_merges_queued_frames_and_loses_bytes_past_its_buffer():
    # the property the stream relies on, shown on the fake itself: frames sent while the board moves are merged,
    # the oldest runs, one echo; on a NyBoard bytes past 64 are lost
    rest = list(posture("rest"))  # where the fake board starts, as the firmware's rest posture
    frames = [protocol.joint_frame(rest[:8] + [65 + k] * 4 + [-55] * 4) for k in range(6)]
    with FakeBoard(pass_s=0.05) as board, BoardLink(open_port(board.port, FAST), FAST) as link:
        link.send_frame(frames[0])  # 10 deg from rest: 6 passes of 50 ms
        wait_until(lambda: board.frames(), 5, "the board to start the first frame's move")
        link.write(b"".join(frames[1:]))  # five frames, 90 bytes, while it moves
        assert not board.settled(), "the five frames must arrive while the board moves (0.3 s)"
        wait_until(lambda: len(board.frames()) == 2 and board.settled(), 5, "the board to run the queued frames")
        wait_until(lambda: (link.poll(), link.frame_echoes() >= 2)[1], 5, "the two echoes")
        link.poll()  # a third echo, had there been one, is on the wire by now
        echoes = link.frame_echoes()
    assert rest != angles_of(board.frames()[0])
    ran = board.frames()
    assert len(ran) == 2 and ran[1].frames == 3  # 54 of the 90 bytes: three frames, read as one
    assert angles_of(ran[1]) == rest[:8] + [66] * 4 + [-55] * 4  # the oldest queued frame ran
    assert board.lost_bytes == 90 - 64 and echoes == 2


def test_a_nyboard_gets_one_frame_at_a_time(bittle_config_file):
    plan = make_plan(load_config(bittle_config_file), rate_hz=50.0, duration_s=1.0)
    with FakeBoard(version="N_250224", pass_s=motion.NYBOARD_PASS_S) as board:
        report = ReplaySession(plan, board.port, timing=FAST, out=QUIET).run()
    assert report.frames_sent + report.skipped == plan.n_frames and report.frames_sent >= 10, report.summary()
    assert all(m.frames == 1 for m in board.frames()) and board.lost_bytes == 0
    assert report.echoes == report.frames_sent == len(board.frames())


# ---------------------------------------------------------------------------------------------- 4. a lost echo
def test_one_lost_echo_costs_one_timeout_not_the_stream(bittle_config_file, capsys):
    plan = make_plan(load_config(bittle_config_file), rate_hz=50.0, duration_s=1.5)
    sent: list[int] = []
    with FakeBoard(drop_echoes=(5,)) as board, stall_meter() as stalls:
        report = ReplaySession(plan, board.port, timing=LOSSY, out=QUIET, on_tick=sent.append).run()
    assert report.echo_misses == 1 and report.echoes == report.frames_sent - 1
    # every later frame had its own echo at once (a few ms; a stream waiting on the wrong echo would take the 0.3 s
    # timeout): the median, as a loaded machine delays a few
    assert np.median(report.round_trip_s) < 0.05, sorted(report.round_trip_s)[-5:]
    # the fifth frame's echo never came: the 0.3 s wait skipped the 15 frames due meanwhile (give or take a tick);
    # after it the stream went on at its rate, skipping only what the machine's measured stalls made it skip
    skipped, fifth = set(range(plan.n_frames)) - set(sent), sent[4]
    assert set(range(fifth + 1, fifth + 15)) <= skipped, (fifth, sorted(skipped))
    after = [k for k in skipped if k > fifth + 16]
    assert len(after) <= stalls.frames_lost(plan.rate_hz) + SKIP_ALLOWANCE, (fifth, sorted(skipped), stalls)
    assert report.skipped == len(skipped) and "missed 1" in report.summary()


# ---------------------------------------------------------------------------------------------- 5. a late banner
def test_a_late_boot_banner_is_not_a_reset(bittle_config_file, capsys):
    # the banner comes 0.15 s after the host's first byte, "?", which it sends after FAST's 0.2 s boot wait
    with FakeBoard(banner_after_s=0.15, boot_from_first_byte=True) as board, stall_meter() as stalls:
        code = replay(bittle_config_file, board.port, "--duration", "0.5")
    out = capsys.readouterr().out
    assert code == 0, out
    assert board.banner_t is not None and board.banner_t < board.messages[0].t  # "?" ran once the board had booted
    # and the whole stream ran: the 25 frames of 0.5 s but those a loaded machine's stalls made it skip
    skipped = 25 - len(board.frames())
    assert "it was still booting" in out and skipped <= stalls.frames_lost(50.0) + SKIP_ALLOWANCE, (skipped, stalls)


def test_a_banner_mid_stream_is_a_reset(bittle_config_file, capsys):
    with FakeBoard(reset_after_frames=10) as board:
        code = replay(bittle_config_file, board.port, "--duration", "2")
    assert code == cli.EXIT_FAULT
    line = last_line(capsys.readouterr().err)
    assert "the board reset during the stream" in line and "after 10 frames" in line
    assert len(board.frames()) == 10 and board.tokens()[-1] == "d"


# ---------------------------------------------------------------------------------------------- 6. the model
@pytest.mark.parametrize("model", ["Bittle X+Arm", "Bittle X+VT", "Bittle RN", "Nybble"])
def test_other_models_are_refused_by_name(bittle_config_file, model, capsys):
    with FakeBoard(model=model, version="B10_250712") as board:
        assert replay(bittle_config_file, board.port) == cli.EXIT_FAULT
    assert board.tokens() == ["?"]
    line = last_line(capsys.readouterr().err)
    assert f"reports model {model!r}" in line and "expected 'Bittle' or 'Bittle X'" in line and "--allow-model" in line


@pytest.mark.parametrize(
    ("model", "extra"), [("Bittle", ()), ("Bittle X", ()), ("Bittle X+Arm", ("--allow-model", "Bittle X+Arm"))]
)
def test_a_plain_bittle_passes_and_a_named_model_may_be_allowed(bittle_config_file, model, extra):
    with FakeBoard(model=model, version="B10_250712") as board:
        assert replay(bittle_config_file, board.port, "--duration", "0.2", *extra) == 0
    assert board.frames()


# ---------------------------------------------------------------------------------------------- 7. one write per frame
class CountingPort:
    """A serial port that records the size of every write."""

    def __init__(self, port):
        self._port, self.writes = port, []

    def write(self, data):
        self.writes.append(bytes(data))
        return self._port.write(data)

    def __getattr__(self, name):
        return getattr(self._port, name)


def test_each_frame_goes_out_in_one_write(bittle_config_file):
    plan = make_plan(load_config(bittle_config_file), rate_hz=50.0, duration_s=0.5)
    with FakeBoard() as board:
        port = CountingPort(open_port(board.port, FAST))
        with BoardLink(port, FAST) as link:
            from bittle.plan import frames
            from bittle.stream import StreamReport, stream

            link.engaged = True
            stream(link, frames(plan), StreamReport(rate_hz=50.0, frames_due=plan.n_frames))
    frame_writes = [w for w in port.writes if w[:1] == b"L"]
    assert frame_writes and all(len(w) == 18 and w[-1:] == b"~" for w in frame_writes)
    assert len(board.frames()) == len(frame_writes)  # each write ran as a frame of its own
    assert all(len(m.args) == 16 and m.frames == 1 for m in board.frames())  # none cut short


@pytest.mark.parametrize(
    ("name", "bluetooth"),
    [
        ("/dev/cu.BittleX_SSP", True),
        ("/dev/rfcomm0", True),
        ("/dev/cu.Bluetooth-Incoming-Port", True),
        ("/dev/ttyUSB0", False),
        ("COM3", False),
    ],
)
def test_bluetooth_ports_are_recognised(name, bluetooth):
    assert is_bluetooth_port(name) is bluetooth


def test_a_bluetooth_port_gets_a_warning(bittle_config_file, capsys):
    assert replay(bittle_config_file, "/dev/rfcomm_not_here") == cli.EXIT_FAULT
    err = capsys.readouterr().err
    assert "looks like a Bluetooth serial port" in err and "split" in err


# ---------------------------------------------------------------------------------------------- 8. versions
@pytest.mark.parametrize("version", ["N230305", "N_230305"])
def test_a_version_with_or_without_underscore_is_a_reply(bittle_config_file, version, capsys):
    with FakeBoard(version=version) as board:
        assert replay(bittle_config_file, board.port, "--duration", "0.2") == 0
    assert f"firmware {version} (NyBoard)" in capsys.readouterr().out
    assert not any(m.gyro_on for m in board.frames())
