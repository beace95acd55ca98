"""The replay against a fake Bittle board on a pseudo-terminal: safe sequence, frames, rate, rest on every exit.

The fake board is written from the OpenCat protocol, independently of ``bittle.protocol``:
- the first byte of a message is its token; an upper-case token takes binary int8 arguments up to ``~``; any other
  token takes ASCII arguments up to ``\\n``; a message with no terminator closes after a 5 ms gap between bytes;
- ``?`` prints the model and the firmware version; every command then prints its token and ``\\r\\n`` (the echo);
- ``G`` toggles gyro balance and echoes ``G`` (now on) or ``g`` (now off); ``gb`` turns it off (BiBoard);
- ``d`` rests: balance off (prints ``g``); the next command turns balance back on (prints ``G``).
It records every message with its arrival time and the gyro state at that moment.
"""

import os
import select
import signal
import threading
import time
import tty
from dataclasses import dataclass

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from bittle import cli
from bittle.link import BoardLink, HandshakeError, LinkError, LinkTiming, open_port
from bittle.plan import load_config, make_plan
from bittle.replay import ReplaySession, read_dry_run
from sweep import compose_config, trial_spec

GAP_S = 0.005  # NyBoard: a message with no terminator ends after this silence
FAST = LinkTiming(
    boot_timeout_s=0.2,
    query_timeout_s=0.3,
    query_attempts=2,
    skill_timeout_s=1.0,
    echo_timeout_s=0.3,
    silence_limit_s=0.8,
    rest_timeout_s=0.3,
)
BITTLE = ["robot=bittle", "grid=none"]
MAX_SKIPPED = 0.03
"""Share of ticks a loaded test machine may stall past a whole period; the replay drops those frames, by design."""


@dataclass
class Message:
    t: float  # monotonic time of arrival, s
    token: str
    args: bytes
    gyro_on: bool  # gyro balance state when the message arrived


class FakeBoard:
    def __init__(
        self,
        model: str = "Bittle",
        version: str = "N_250224",
        answer_query: bool = True,
        gyro_on: bool = True,
        echo_frames: bool = True,
        banner_after_s: float | None = None,
        close_after_frames: int | None = None,
        on_frame=None,
    ) -> None:
        self.model, self.version, self.answer_query = model, version, answer_query
        self.gyro_on, self.echo_frames = gyro_on, echo_frames
        self.banner_after_s, self.close_after_frames, self.on_frame = banner_after_s, close_after_frames, on_frame
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo or line editing before the driver configures the port
        self.port = os.ttyname(self.slave)
        self.messages: list[Message] = []
        self.banner_t: float | None = None  # when the boot banner was printed
        self.after_rest = False
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._serve, daemon=True)

    # ------------------------------------------------------------------ what it received
    def tokens(self) -> list[str]:
        return [m.token for m in self.messages]

    def frames(self) -> list[Message]:
        return [m for m in self.messages if m.token == "L"]

    def summary(self) -> list[str]:
        """Tokens with runs of L frames collapsed: ['?', 'k', 'G', 'L*100', 'd']."""
        out: list[str] = []
        for tok in self.tokens():
            if tok == "L" and out and out[-1].startswith("L"):
                n = int(out[-1][2:]) + 1 if "*" in out[-1] else 2
                out[-1] = f"L*{n}"
            else:
                out.append(tok)
        return [("L*1" if t == "L" else t) for t in out]

    # ------------------------------------------------------------------ the board
    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=2)
        self._close_master()
        os.close(self.slave)

    def _close_master(self):
        if not self._closed:
            self._closed = True
            os.close(self.master)

    def _say(self, text: str) -> None:
        os.write(self.master, text.encode() + b"\r\n")

    def _serve(self) -> None:
        start = time.monotonic()
        banner_due = None if self.banner_after_s is None else start + self.banner_after_s
        msg = bytearray()
        last_byte = 0.0
        while not self._stop.is_set() and not self._closed:
            if banner_due is not None and time.monotonic() >= banner_due:
                for line in ("Flush the serial buffer...", "* Start *", "Bittle", "Ready!"):
                    self._say(line)
                banner_due, self.banner_t = None, time.monotonic()
            ready, _, _ = select.select([self.master], [], [], 0.001)
            if not ready:
                if msg and time.monotonic() - last_byte > GAP_S:
                    self._handle(bytes(msg))
                    msg.clear()
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            last_byte = time.monotonic()
            for b in data:
                msg.append(b)
                token = chr(msg[0])
                binary = token.isupper()
                if (binary and b == ord("~") and len(msg) > 1) or (not binary and b == ord("\n")):
                    self._handle(bytes(msg))
                    msg.clear()
                    if self._closed:
                        return

    def _handle(self, raw: bytes) -> None:
        token = chr(raw[0])
        binary = token.isupper()
        args = raw[1:]
        if binary and args.endswith(b"~"):
            args = args[:-1]
        elif not binary:
            args = args.rstrip(b"\n")
        self.messages.append(Message(time.monotonic(), token, args, self.gyro_on))
        if self.after_rest:  # the command after a rest turns balance back on
            self.after_rest = False
            self.gyro_on = True
            self._say("G")
        if token == "?":
            if not self.answer_query:
                return
            self._say(self.model)
            self._say(self.version)
        elif token == "G":
            self.gyro_on = not self.gyro_on
            self._say("G" if self.gyro_on else "g")
            return
        elif token == "g" and args in (b"b", b"B"):
            self.gyro_on = args == b"B"
            token = "g"
        elif token == "d":
            self.gyro_on = False
            self.after_rest = True
            self._say("g")
        elif token == "L":
            assert len(args) == 16, f"L frame with {len(args)} angles"
            if self.on_frame is not None:
                self.on_frame(len(self.frames()))
            if self.close_after_frames is not None and len(self.frames()) >= self.close_after_frames:
                self._close_master()  # the cable is pulled
                return
            if not self.echo_frames:
                return
        self._say(token)


def angles_of(m: Message) -> list[int]:
    return [b - 256 if b > 127 else b for b in m.args]


@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("bittle") / "best.yaml"
    path.write_text(OmegaConf.to_yaml(compose_config(BITTLE), resolve=True))
    return path


@pytest.fixture(scope="module")
def limits():
    fw = trial_spec(compose_config(BITTLE)).robot.firmware
    lo = np.zeros(16, dtype=int)
    hi = np.zeros(16, dtype=int)
    for leg in fw.legs.values():
        lo[leg.hip_index], hi[leg.hip_index] = fw.hip_limits_deg
        lo[leg.knee_index], hi[leg.knee_index] = fw.knee_limits_deg
    return lo, hi


def replay(config_file, port, *extra, on_tick=None):
    return cli.main(["replay", str(config_file), "--port", port, *extra], timing=FAST, on_tick=on_tick)


def one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------------------------------------- a full run
def test_full_run_safe_sequence_frames_rate_and_rest(config_file, limits, tmp_path, capsys):
    duration, rate = 2.0, 50.0
    sent: list[int] = []
    with FakeBoard() as board:
        code = replay(config_file, board.port, "--duration", str(duration), "--rate", str(rate), on_tick=sent.append)
    out = capsys.readouterr().out
    assert code == 0, out
    n = round(duration * rate)
    assert n - len(sent) <= MAX_SKIPPED * n and sent[0] == 0
    assert board.summary() == ["?", "k", "G", f"L*{len(sent)}", "d"]
    assert board.messages[1].args == b"balance"
    frames = board.frames()
    assert not any(m.gyro_on for m in frames)  # gyro balance was off before the first frame and stayed off
    lo, hi = limits
    for m in frames:
        a = np.array(angles_of(m))
        assert len(m.args) == 16 and np.all(a >= lo) and np.all(a <= hi), a
    assert board.gyro_on is False and board.after_rest  # ended resting
    # the board's own clock: frames arrived at the asked rate (within 10 %)
    t = np.array([m.t for m in frames])
    measured = (len(t) - 1) / (t[-1] - t[0])
    assert abs(measured - rate) / rate < 0.10, measured
    print(
        f"\nmeasured at the fake board: {measured:.2f} Hz over {len(t)} frames, jitter {np.diff(t).std() * 1e3:.2f} ms"
    )
    # the frames are the dry run's, byte for byte
    dry = tmp_path / "dry.txt"
    assert cli.main(["replay", str(config_file), "--dry-run", str(dry), "--duration", str(duration)]) == 0
    _, expected = read_dry_run(dry)
    np.testing.assert_array_equal(np.array([angles_of(m) for m in frames]), expected[sent])
    assert "board: Bittle, firmware N_250224 (NyBoard)" in out and "gyro balance off (echo g)" in out
    assert "missing 0" in out and "robot sent to rest (d)" in out


def test_no_ack_streams_at_the_rate_and_counts_echoes(config_file):
    plan = make_plan(load_config(config_file), rate_hz=50.0, duration_s=2.0)
    with FakeBoard() as board:
        session = ReplaySession(plan, board.port, ack=False, timing=FAST, out=lambda _s: None)
        report = session.run()
    assert report.frames_sent + report.skipped == 100 and report.skipped <= MAX_SKIPPED * 100
    assert report.echoes == report.frames_sent == len(board.frames()) and report.missing_echoes == 0
    assert abs(report.achieved_hz - 50.0) < 5.0, report.summary()
    assert board.tokens()[-1] == "d"
    print(f"\nno-ack: {report.summary()}")


def test_gyro_found_off_is_toggled_twice_to_end_off(config_file):
    with FakeBoard(gyro_on=False) as board:
        assert replay(config_file, board.port, "--duration", "0.2") == 0
    assert board.summary()[:4] == ["?", "k", "G", "G"]
    assert not any(m.gyro_on for m in board.frames())


def test_biboard_gets_gb(config_file):
    with FakeBoard(model="Bittle X", version="B10_241013") as board:
        assert replay(config_file, board.port, "--duration", "0.2") == 0
    assert board.summary() == ["?", "k", "g", f"L*{len(board.frames())}", "d"]
    assert board.messages[2].args == b"b"
    assert not any(m.gyro_on for m in board.frames())


def test_a_board_that_resets_on_open_is_waited_for(config_file):
    timing = LinkTiming(boot_timeout_s=3.0, query_timeout_s=0.3)
    with FakeBoard(banner_after_s=0.3) as board:
        start = time.monotonic()
        link = BoardLink(open_port(board.port, timing), timing)
        with link:
            assert link.boot() is True
            info = link.handshake()
        query_t = board.messages[0].t
    assert (info.model, info.firmware, info.board) == ("Bittle", "N_250224", "NyBoard")
    assert board.banner_t is not None and board.banner_t < query_t  # asked only once the board had booted
    assert query_t - start < 1.5  # long before the 3 s boot timeout
    assert board.tokens() == ["?"]  # banner lines were flushed, nothing else sent, robot untouched


# ---------------------------------------------------------------------------------------------- rest on every exit
def test_interrupt_mid_stream_sends_rest(config_file, capsys):
    calls: list[int] = []

    def hook(i):
        calls.append(i)
        if i >= 25:
            raise KeyboardInterrupt

    with FakeBoard() as board:
        code = replay(config_file, board.port, "--duration", "5", on_tick=hook)
    assert code == cli.EXIT_INTERRUPTED
    n = len(calls) - 1  # the interrupted tick sent nothing
    assert board.summary() == ["?", "k", "G", f"L*{n}", "d"]
    line = one_line(capsys.readouterr().err)
    assert f"interrupted after {n} frames; robot sent to rest (d)" in line


def test_ctrl_c_signal_mid_stream_sends_rest(config_file, capsys):
    def ctrl_c(n_frames):
        if n_frames == 30:
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    with FakeBoard(on_frame=ctrl_c) as board:
        code = replay(config_file, board.port, "--duration", "5")
    assert code == cli.EXIT_INTERRUPTED
    summary = board.summary()
    assert summary[:3] == ["?", "k", "G"] and summary[-1] == "d"
    assert 30 <= len(board.frames()) <= 35  # stopped within a few ticks of the Ctrl-C
    assert "robot sent to rest (d)" in one_line(capsys.readouterr().err)


def test_port_closing_mid_stream_ends_with_one_line(config_file, capsys):
    with FakeBoard(close_after_frames=20) as board:
        code = replay(config_file, board.port, "--duration", "5")
    assert code == cli.EXIT_FAULT
    assert len(board.frames()) == 20
    line = one_line(capsys.readouterr().err)
    assert line.startswith("bittle: error:") and board.port in line and "after 20 frames" in line
    assert "rest (d) could not be sent" in line


def test_a_board_that_stops_echoing_is_rested(config_file, capsys):
    with FakeBoard(echo_frames=False) as board:
        code = cli.main(["replay", str(config_file), "--port", board.port, "--duration", "5", "--no-ack"], timing=FAST)
    assert code == cli.EXIT_FAULT
    line = one_line(capsys.readouterr().err)
    assert "not listening" in line and "robot sent to rest (d)" in line
    n = len(board.frames())
    assert 0.8 * 50 * 0.8 <= n <= 1.2 * 50 * 1.2  # about silence_limit_s of frames
    assert board.tokens()[-1] == "d"


# ---------------------------------------------------------------------------------------------- refusals
def test_no_reply_to_query_refuses_and_sends_nothing_else(config_file, capsys):
    with FakeBoard(answer_query=False) as board:
        code = replay(config_file, board.port)
    assert code == cli.EXIT_FAULT
    assert board.tokens() == ["?", "?"]  # two tries, then nothing: no stand, no rest, robot untouched
    line = one_line(capsys.readouterr().err)
    assert "no reply to '?'" in line and board.port in line and "robot untouched" in line


def test_another_model_is_refused(config_file, capsys):
    with FakeBoard(model="Nybble") as board:
        assert replay(config_file, board.port) == cli.EXIT_FAULT
    assert board.tokens() == ["?"]
    assert "reports model 'Nybble'" in one_line(capsys.readouterr().err)


def test_handshake_error_from_the_link_api():
    with FakeBoard(answer_query=False) as board, BoardLink(open_port(board.port, FAST), FAST) as link:
        with pytest.raises(HandshakeError, match="no reply"):
            link.handshake()
        assert not link.engaged


def test_missing_port_names_it_and_lists_the_ports_found(config_file, capsys, monkeypatch):
    @dataclass
    class Port:
        device: str
        description: str = "USB Serial"

    monkeypatch.setattr("bittle.link.list_ports.comports", lambda: [Port("/dev/ttyUSB7"), Port("/dev/ttyS0")])
    code = replay(config_file, "/dev/ttyBITTLE_NOT_HERE")
    assert code == cli.EXIT_FAULT
    line = one_line(capsys.readouterr().err)
    assert "serial port /dev/ttyBITTLE_NOT_HERE not found" in line
    assert "ports found: /dev/ttyS0, /dev/ttyUSB7" in line and "robot untouched" in line


def test_list_ports_gives_a_hint(capsys, monkeypatch):
    monkeypatch.setattr("bittle.link.list_ports.comports", lambda: [])
    assert cli.main(["replay", "--list-ports"]) == 0
    out = capsys.readouterr().out
    assert "no serial ports found" in out and "hint:" in out


def test_clamp_refusal_happens_before_the_port_opens(tmp_path, capsys):
    data = yaml.safe_load(OmegaConf.to_yaml(compose_config([*BITTLE, "mapping.knee_range=2.5"]), resolve=True))
    cfg = tmp_path / "wide.yaml"
    cfg.write_text(yaml.safe_dump(data))
    with FakeBoard() as board:
        assert replay(cfg, board.port) == cli.EXIT_USAGE
        time.sleep(0.05)
    assert board.messages == []
    assert "knee" in one_line(capsys.readouterr().err)


# ---------------------------------------------------------------------------------------------- poses
def test_pose_balance_sends_the_descriptions_balance_and_leaves_it_standing(capsys):
    with FakeBoard() as board:
        assert cli.main(["pose", "balance", "--port", board.port], timing=FAST) == 0
    assert board.tokens() == ["?", "k", "L"]
    assert angles_of(board.frames()[0]) == [0] * 8 + [30] * 8
    assert "should not have moved" in capsys.readouterr().out


def test_pose_rest_sends_d_once():
    with FakeBoard() as board:
        assert cli.main(["pose", "rest", "--port", board.port], timing=FAST) == 0
    assert board.tokens() == ["?", "d"]


def test_stream_raises_link_error_on_a_silent_board_in_ack_mode(config_file):
    plan = make_plan(load_config(config_file), duration_s=3.0)
    with FakeBoard(echo_frames=False) as board:
        session = ReplaySession(plan, board.port, ack=True, timing=FAST, out=lambda _s: None)
        with pytest.raises(LinkError, match="not listening"):
            session.run()
    assert session.report.frames_sent >= 2 and board.tokens()[-1] == "d"
    assert session.report.missing_echoes == session.report.frames_sent


def test_a_stalled_tick_drops_stale_frames_and_sends_each_for_its_own_time(config_file, tmp_path):
    sent: list[int] = []

    def slow(i):
        sent.append(i)
        if i == 10:
            time.sleep(0.065)  # a stall of three 20 ms periods

    plan = make_plan(load_config(config_file), rate_hz=50.0, duration_s=1.0)
    with FakeBoard() as board:
        report = ReplaySession(plan, board.port, timing=FAST, out=lambda _s: None, on_tick=slow).run()
    assert report.skipped >= 2 and report.frames_sent == 50 - report.skipped == len(sent)
    assert 10 in sent and 11 not in sent and 12 not in sent  # due during the stall: dropped, not sent late
    dry = tmp_path / "dry.txt"
    assert cli.main(["replay", str(config_file), "--dry-run", str(dry), "--duration", "1"]) == 0
    _, expected = read_dry_run(dry)
    np.testing.assert_array_equal(np.array([angles_of(m) for m in board.frames()]), expected[sent])


def test_an_unexpected_error_still_rests_the_robot(config_file, capsys):
    calls: list[int] = []

    def bug(i):
        calls.append(i)
        if i >= 5:
            raise RuntimeError("a bug in the loop")

    with FakeBoard() as board:
        code = replay(config_file, board.port, "--duration", "2", on_tick=bug)
    assert code == cli.EXIT_FAULT
    assert board.summary() == ["?", "k", "G", f"L*{len(calls) - 1}", "d"]
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == (
        "bittle: error: unexpected RuntimeError: a bug in the loop; robot sent to rest (d)"
    )
