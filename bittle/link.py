"""The serial link to a Bittle's board (pyserial): open, wait for boot, handshake, stand, gyro off, frames, rest.

The serial object is passed in (a real port from :func:`open_port`, or anything with pyserial's ``read``, ``write``,
``in_waiting``, ``flush``, ``reset_input_buffer`` and ``close``). Expected faults (no such port, no reply, a cable
pulled) raise :class:`LinkError` with a one-line message; pyserial's own errors are ``serial.SerialException``
(an ``OSError`` from the port) and are caught one level up. Used as a context manager, the link sends ``d`` (rest)
on the way out whenever it has moved the robot, whatever ended the block, and closes the port.

A boot banner (``Ready!``) before the robot moved is a late boot; after the stand and before the first frame it
is a reboot (gyro balance back on: the session stops); after the first frame it is a reset. Each ``L`` frame is
written in one call: the firmware closes a message after a 5 ms (NyBoard) / 10 ms (BiBoard) gap between bytes.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import serial
from serial.tools import list_ports

from opencat import protocol, versions
from opencat.boards import BAUD, DISPLAY_NAMES
from sweep.commands import python_command


class LinkError(Exception):
    """An expected fault of the link or the board; the message is one line for the user."""


class PortNotFound(LinkError):
    pass


class HandshakeError(LinkError):
    pass


@dataclass(frozen=True)
class LinkTiming:
    """Timeouts of the link, s. The defaults are for a real board; tests pass shorter ones."""

    boot_timeout_s: float = 5.0  # the NyBoard resets on open and prints "Ready!" a few seconds later
    query_timeout_s: float = 2.0  # per attempt, for the reply to "?"
    query_attempts: int = 2  # a NyBoard still booting after boot_timeout_s gets a second "?"
    skill_timeout_s: float = 5.0  # kbalance echoes once the posture transition is done
    echo_timeout_s: float = 1.0  # Petoi's own tool waits about 1 s for the echo of an L frame
    silence_limit_s: float = 1.5  # no echo for this long while streaming: the board is not listening, stop
    rest_timeout_s: float = 1.0  # wait for the echo of the final "d" before closing the port
    poll_s: float = 0.002  # the port's read timeout: a read that waits for its first byte gives up after this
    write_timeout_s: float = 1.0  # a write blocked this long (e.g. a stalled Bluetooth link) is a fault


DEFAULT_TIMING = LinkTiming()


class GyroError(LinkError):
    """Gyro balance could not be confirmed off; raised before the first frame."""


@dataclass(frozen=True)
class BoardInfo:
    model: str  # e.g. "Bittle", "Bittle X"
    version: versions.FirmwareVersion  # e.g. N_250224: board and date

    @property
    def firmware(self) -> str:
        return self.version.text

    @property
    def board(self) -> str:
        """``nyboard`` or ``biboard`` (opencat.boards)."""
        return self.version.board


ACCEPTED_MODELS = ("Bittle", "Bittle X")
"""Models whose joints and balance the robot description (conf/robot/bittle.yaml) describes. Others that report a
name with "Bittle" in it differ: ``Bittle X+Arm`` (an arm on joints 1-2, another balance), ``Bittle X+VT``,
``Bittle RN`` (OpenCatEsp32 src/OpenCat.h ``MODEL``)."""
BLUETOOTH_MARKERS = ("_ssp", "rfcomm", "bluetooth")
"""Parts of a port name that mean Bluetooth serial: BiBoard ``..._SSP``, Linux ``/dev/rfcomm0``, macOS
``/dev/cu.Bluetooth-...``, Windows device names (case ignored)."""


def is_bluetooth_port(name: str, description: str = "") -> bool:
    """True if the port's name (or pyserial's description of it) says Bluetooth."""
    text = f"{name} {description}".lower()
    return any(marker in text for marker in BLUETOOTH_MARKERS)


def bluetooth_warning(name: str) -> str:
    return (
        f"warning: {name} looks like a Bluetooth serial port: a pause inside a frame (the radio, a busy host) makes "
        "the board run it cut short and read the rest as commands; each frame is written in one call, but "
        "Bluetooth can still split it. USB is safer"
    )


def gyro_unsupported(info: BoardInfo) -> str:
    """Why gyro balance cannot be turned off and confirmed on this firmware (versions.gyro_method gave None)."""
    return (
        f"{DISPLAY_NAMES[info.board]} firmware {info.firmware} predates the G gyro-balance toggle "
        f"(NyBoard {versions.NYBOARD_G_SINCE}): "
        "gyro balance cannot be turned off and confirmed; update the firmware (Petoi Desktop App)"
    )


def port_names() -> list[str]:
    """Serial ports pyserial can see, sorted."""
    return sorted(p.device for p in list_ports.comports())


def port_hint(platform: str = sys.platform) -> str:
    """Where a Bittle's USB adapter or Bluetooth link shows up on this OS."""
    if platform.startswith("linux"):
        return (
            "Linux: USB adapter /dev/ttyUSB* (CH340/CP2102) or /dev/ttyACM*; Bluetooth: pair, then "
            "`sudo rfcomm bind 0 <MAC>` gives /dev/rfcomm0; Raspberry Pi header /dev/ttyS0 or /dev/ttyAMA0; "
            "permission denied: add yourself to the dialout group"
        )
    if platform == "darwin":
        return (
            "macOS: USB adapter /dev/cu.usbserial-*, /dev/cu.wchusbserial* or /dev/cu.usbmodem*; "
            "Bluetooth: pair in System Settings, then /dev/cu.<robot name> (BiBoard: the one ending in _SSP)"
        )
    if platform.startswith("win"):
        return (
            "Windows: COMx (Device Manager > Ports); Bluetooth: pairing adds two COM ports, use the outgoing one "
            "(BiBoard: the _SSP device)"
        )
    return "look for the USB serial adapter or the paired Bluetooth serial port"


def list_ports_text(platform: str = sys.platform) -> str:
    """The ports found with their descriptions, then the OS hint."""
    ports = sorted(list_ports.comports(), key=lambda p: p.device)
    lines = [f"{p.device}  {p.description}" for p in ports] or ["no serial ports found"]
    return "\n".join([*lines, f"hint: {port_hint(platform)}"])


EXCLUSIVE = True if os.name == "posix" else None
"""pyserial's ``exclusive``: on POSIX an advisory lock (``flock``) that a second exclusive open of the port is refused
by; None elsewhere (Windows opens a COM port for one program only)."""


def open_port(name: str, timing: LinkTiming = DEFAULT_TIMING) -> serial.Serial:
    """Open ``name`` at the boards' baud, 8N1; PortNotFound (listing the ports found) if there is no such port,
    LinkError if ``name`` is a file or a directory, not a device."""
    if os.path.isfile(name) or os.path.isdir(name):  # pyserial's own error says only that it cannot configure it
        kind = "a directory" if os.path.isdir(name) else "a regular file"
        raise LinkError(
            f"{name} is {kind}, not a serial port: give the robot's port "
            f"({python_command()} -m bittle replay --list-ports), or a virtual Bittle's (python -m bittle.virtual)"
        )
    try:
        return serial.Serial(
            port=name,
            baudrate=BAUD,
            bytesize=serial.EIGHTBITS,
            parity=serial.PARITY_NONE,
            stopbits=serial.STOPBITS_ONE,
            timeout=timing.poll_s,
            write_timeout=timing.write_timeout_s,
            exclusive=EXCLUSIVE,
        )
    except serial.SerialException as exc:
        code = getattr(exc, "errno", None)
        if code in (errno.EAGAIN, errno.EWOULDBLOCK):  # the exclusive lock is held
            raise LinkError(
                f"serial port {name} is in use by another program (another replay, a monitor): two programs on "
                "one board interleave their commands; stop the other one first"
            ) from None
        found = port_names()
        if code is None and os.path.exists(name) and name not in found:  # /dev/null: a device, but no tty
            raise LinkError(
                f"{name} is not a serial port (it cannot be configured as one: {exc}); give the robot's port "
                f"({python_command()} -m bittle replay --list-ports), or a virtual Bittle's (python -m bittle.virtual)"
            ) from None
        if code == errno.ENOENT or (code is None and name not in found):
            raise PortNotFound(
                f"serial port {name} not found; ports found: {', '.join(found) or 'none'} "
                f"({python_command()} -m bittle replay --list-ports)"
            ) from None
        if code in (errno.EACCES, errno.EPERM):
            raise LinkError(
                f"permission denied on serial port {name}: on Linux add yourself to the dialout group "
                "(sudo usermod -aG dialout $USER) and log in again"
            ) from None
        if code == errno.EBUSY:
            raise LinkError(
                f"serial port {name} is busy: close the other program using it (Petoi app, monitor)"
            ) from None
        raise LinkError(f"cannot open serial port {name}: {exc}") from None


class BoardLink:
    """One session with the board over an open serial port."""

    def __init__(self, port, timing: LinkTiming = DEFAULT_TIMING) -> None:
        self.port = port
        self.name = getattr(port, "port", None) or "the serial port"
        self.timing = timing
        self.engaged = False  # a command that moves the robot has been sent: rest it on the way out
        self.hold = False  # leave the robot in its last posture on a clean exit (pose balance)
        self.rest_sent = False
        self.rest_error: str | None = None
        self.echoes: dict[str, int] = {}  # echo lines seen, by token
        self.last_echo_s = time.monotonic()
        self.frames_sent = 0
        self.late_boots = 0  # boot banners before anything moved the robot: a board still booting, not a reset
        self.reboots_before_stream = 0  # banners after the stand, before the first frame: gyro state lost
        self.board_reset = False  # a banner after the first frame: the board reset mid-stream
        self.overflows = 0
        self._lines = protocol.LineBuffer()
        self._queue: list[str] = []
        self.on_write: Callable[[bytes], None] | None = None  # told every command written (the replay's record)
        self.on_line: Callable[[str], None] | None = None  # told every line read, as it is read

    # ------------------------------------------------------------------------------------------ low level
    def write(self, data: bytes) -> None:
        if self.on_write is not None:
            self.on_write(data)
        self.port.write(data)

    def poll(self, timeout_s: float | None = None) -> None:
        """Read what is waiting, count echoes, queue lines for :meth:`wait_for`. With nothing waiting: block up to
        ``timeout_s`` s until bytes come (on the port's file descriptor: woken by the first byte, not by a poll
        interval), or, with None or a port without one, at most the port's own short read timeout (poll_s)."""
        if timeout_s is not None and not self.port.in_waiting and not self._readable(timeout_s):
            return
        waiting = self.port.in_waiting
        data = self.port.read(waiting or 1)
        if not data:
            return
        for line in self._lines.feed(data):
            if self.on_line is not None:
                self.on_line(line)
            if line.startswith(protocol.READY_BANNER):
                self._banner()
            if protocol.OVERFLOW in line:  # NyBoard "OVF"; BiBoard "Cmd Length: <n>OVF<token>"
                self.overflows += 1
            if len(line) == 1:
                self.echoes[line] = self.echoes.get(line, 0) + 1
                self.last_echo_s = time.monotonic()
            self._queue.append(line)

    def _readable(self, timeout_s: float) -> bool:
        """Bytes (or a hang-up, which the read then reports) came within ``timeout_s`` s; True at once where the port
        has no file descriptor to wait on (Windows, pyserial's URL ports: the read waits its own timeout)."""
        if os.name != "posix":
            return True
        try:
            fd = self.port.fileno()
        except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation is an OSError and a ValueError
            return True
        return bool(select.select([fd], [], [], max(0.0, timeout_s))[0])

    def _banner(self) -> None:
        """Classify a boot banner by when it came: late boot, reboot before the stream, or reset mid-stream."""
        if self.frames_sent:
            self.board_reset = True
        elif self.engaged:
            self.reboots_before_stream += 1
        else:
            self.late_boots += 1

    def wait_for(self, accept: Callable[[str], bool], timeout_s: float) -> tuple[list[str], str | None]:
        """(lines before it, the first line that ``accept`` takes), or (all lines read, None) after ``timeout_s``."""
        seen: list[str] = []
        deadline = time.monotonic() + timeout_s
        while True:
            while self._queue:
                line = self._queue.pop(0)
                if accept(line):
                    return seen, line
                seen.append(line)
            left = deadline - time.monotonic()
            if left <= 0:
                return seen, None
            self.poll(left)

    def command(self, data: bytes, timeout_s: float, what: str, echo: str | None = None) -> list[str]:
        """Send one command and wait for its echo (``echo``, default its token); the lines printed before it.
        LinkError if none comes."""
        token = protocol.echo_token(data) if echo is None else echo
        self.write(data)
        seen, echo = self.wait_for(lambda line: line == token, timeout_s)
        if echo is None:
            got = ", ".join(repr(s) for s in seen[-3:]) or "nothing"
            raise LinkError(f"no echo {token!r} to {what} from {self.name} within {timeout_s:g} s (got {got})")
        return seen

    # ------------------------------------------------------------------------------------------ the safe sequence
    def boot(self) -> bool:
        """Wait for a board that resets on open ("Ready!") up to boot_timeout_s, then flush; True if it said so."""
        _, ready = self.wait_for(lambda line: line.startswith(protocol.READY_BANNER), self.timing.boot_timeout_s)
        self.port.reset_input_buffer()
        self._queue.clear()
        self._lines = protocol.LineBuffer()
        self.late_boots = 0
        return ready is not None

    def handshake(self, allow_models: Sequence[str] = ()) -> BoardInfo:
        """Ask ``?`` for model and firmware; HandshakeError (robot untouched) without a Bittle's reply.

        Only ACCEPTED_MODELS pass, and any model named in ``allow_models`` exactly as the board reports it.
        """
        lines: list[str] = []
        reply = None
        for _ in range(self.timing.query_attempts):
            self.write(protocol.QUERY)
            seen, echo = self.wait_for(lambda line: line == protocol.QUERY_TOKEN, self.timing.query_timeout_s)
            lines += seen
            reply = versions.parse_query_reply(seen)
            if reply is not None:
                break
        if reply is None:
            got = f"got only {', '.join(repr(s) for s in lines[-3:])}" if lines else "got nothing"
            raise HandshakeError(
                f"no reply to '?' from {self.name} after {self.timing.query_attempts} tries of "
                f"{self.timing.query_timeout_s:g} s ({got}): is it a Bittle running OpenCat at {BAUD} baud, "
                "with the battery switched on?"
            )
        model, version = reply
        if model not in ACCEPTED_MODELS and model not in allow_models:
            raise HandshakeError(
                f"the board on {self.name} reports model {model!r} ({version}), expected "
                f"{' or '.join(repr(m) for m in ACCEPTED_MODELS)}: conf/robot/bittle.yaml describes a plain Bittle's "
                f"joints and balance (--allow-model {shlex.quote(model)} sends to it anyway)"
            )
        parsed = versions.parse_version(version)
        assert parsed is not None  # parse_query_reply found it as a version
        return BoardInfo(model=model, version=parsed)

    def stand(self) -> None:
        """``kbalance``: the firmware's own stand, the CPG's starting posture."""
        self.engaged = True
        self.command(protocol.BALANCE, self.timing.skill_timeout_s, "kbalance")

    def gyro_on(self, info: BoardInfo) -> str:
        """Turn the firmware's gyro balance on, confirmed from what it prints (a skill played with balance, as
        Petoi's run); what confirmed it. GyroError if it cannot be confirmed on."""
        method = versions.gyro_method(info.version)
        if method is None:
            raise GyroError(gyro_unsupported(info))
        self.engaged = True
        if method == versions.GYRO_SET_METHOD:
            seen = self.command(protocol.GYRO_ON_QUERY_BIBOARD, self.timing.echo_timeout_s, "gB? (gyro balance on)")
            states = [s for s in map(versions.gyro_balance_state, seen) if s is not None]
            if not states or not states[-1]:
                raise GyroError(f"gyro balance not confirmed on after gB? on {info.firmware}")
            return "gB?: Gyro state Balance-1"
        return self._toggle_gyro(protocol.GYRO_ON_ECHO, info)

    def gyro_off(self, info: BoardInfo) -> str:
        """Turn the firmware's gyro balance off, confirmed from what it prints; what confirmed it, for the log.

        The method depends on the board and firmware date (:func:`opencat.versions.gyro_method`). GyroError, with the
        robot standing, if the state cannot be confirmed off: the caller stops before the first frame.
        """
        method = versions.gyro_method(info.version)
        if method is None:
            raise GyroError(gyro_unsupported(info))
        self.engaged = True
        if method == versions.GYRO_SET_METHOD:
            seen = self.command(protocol.GYRO_OFF_QUERY_BIBOARD, self.timing.echo_timeout_s, "gb? (gyro balance off)")
            states = [s for s in map(versions.gyro_balance_state, seen) if s is not None]
            if not states:
                got = ", ".join(repr(s) for s in seen[-3:]) or "only the echo"
                raise GyroError(
                    f"gyro balance not confirmed off on {info.firmware}: no '{versions.GYRO_STATE_PREFIX} Balance-0' "
                    f"line after gb? (got {got})"
                )
            if states[-1]:
                raise GyroError(f"gyro balance still on after gb? on {info.firmware} (its state line says Balance-1)")
            return "gb?: Gyro state Balance-0"
        return self._toggle_gyro(protocol.GYRO_OFF_ECHO, info)

    def _toggle_gyro(self, want: str, info: BoardInfo) -> str:
        """Send ``G`` (a toggle) until its echo is ``want`` (``G`` on, ``g`` off), at most twice: one extra send if
        the first one turned it the other way. What confirmed it; GyroError if it could not be."""
        state, other = ("on", "off") if want == protocol.GYRO_ON_ECHO else ("off", "on")
        states = []
        for _ in range(2):
            self.write(protocol.GYRO_TOGGLE)
            _, echo = self.wait_for(
                lambda line: line in (protocol.GYRO_ON_ECHO, protocol.GYRO_OFF_ECHO), self.timing.echo_timeout_s
            )
            if echo is None:
                raise GyroError(f"gyro balance not confirmed {state}: no echo 'G' or 'g' to G from {self.name}")
            states.append(echo)
            if echo == want:
                return "G: echo " + " ".join(states)
        raise GyroError(
            f"gyro balance still {other} after two G toggles on {info.firmware} (echoes {' '.join(states)}, "
            f"expected a '{want}')"
        )

    def send_frame(self, frame: bytes) -> None:
        """Write one ``L`` frame in one call: a frame split by a pause runs cut short (its tail is read as commands)."""
        self.engaged = True
        if self.on_write is not None:
            self.on_write(frame)
        written = self.port.write(frame)
        if written is not None and written != len(frame):
            raise LinkError(f"wrote {written} of the {len(frame)} bytes of an L frame to {self.name}")
        self.frames_sent += 1

    def frame_echoes(self) -> int:
        return self.echoes.get(protocol.FRAME_TOKEN, 0)

    def wait_new_frame_echo(self, before: int, timeout_s: float) -> bool:
        """Wait until an ``L`` echo beyond the ``before`` already counted comes (True), or ``timeout_s`` passes or
        the board has been silent for silence_limit_s (False); a reset banner also ends the wait."""
        deadline = min(time.monotonic() + timeout_s, self.last_echo_s + self.timing.silence_limit_s)
        while self.frame_echoes() <= before:
            left = deadline - time.monotonic()
            if left <= 0 or self.board_reset:
                return False
            self.poll(left)
        return True

    def forget_lines(self) -> None:
        """Drop the lines read so far (echoes and overflows stay counted): a stream reads counts, not lines."""
        self._queue.clear()

    def take_lines(self) -> list[str]:
        """The lines read so far and not yet waited for, in order; the queue is left empty."""
        lines, self._queue = self._queue, []
        return lines

    def resync(self) -> bool:
        """Send ``?`` until the board answers it (model, version, echo), at most query_attempts times: a ``?`` read
        inside the rest of a message cut short gets no answer, and once one is answered the board reads each command
        as sent. True if it answered."""
        for _ in range(self.timing.query_attempts + 1):
            self.write(protocol.QUERY)
            seen, echo = self.wait_for(lambda line: line == protocol.QUERY_TOKEN, self.timing.query_timeout_s)
            if echo is not None and versions.parse_query_reply(seen) is not None:
                return True
        return False

    def wait_quiet(self, quiet_s: float, limit_s: float, ignore: Callable[[str], bool]) -> bool:
        """Read until no line but those ``ignore`` takes (the IMU's print) has come for ``quiet_s`` s (True), or
        ``limit_s`` s passed (False): the board has read and run what was still on its way."""
        end = time.monotonic() + limit_s
        last = time.monotonic()
        while (now := time.monotonic()) < end:
            if now - last >= quiet_s:
                return True
            self.poll(min(end, last + quiet_s) - now)
            if any(not ignore(line) for line in self.take_lines()):
                last = time.monotonic()
        return False

    def rest(self) -> None:
        """``d``: servos off, robot folded; wait briefly for the echo so the byte is out before the port closes."""
        self.write(protocol.REST)
        self.port.flush()
        self.rest_sent = True
        self.wait_for(lambda line: line == protocol.REST_TOKEN, self.timing.rest_timeout_s)

    def close(self, rest: bool) -> None:
        """Send ``d`` if asked and the robot was moved (errors kept in ``rest_error``), then close the port."""
        if rest and self.engaged:
            try:
                self.rest()
            except (serial.SerialException, OSError) as exc:
                self.rest_error = str(exc) or type(exc).__name__
        with contextlib.suppress(serial.SerialException, OSError):  # a port that is gone is closed
            self.port.close()

    def __enter__(self) -> BoardLink:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(rest=exc_type is not None or not self.hold)
