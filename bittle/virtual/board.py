"""The OpenCat firmware's serial protocol as a state machine in board time: what a NyBoard or a BiBoard reads, runs
and prints. One implementation, used by the virtual Bittle (``python -m bittle.virtual``) and by the tests' fake
board; written from the firmware sources, not from the driver (``bittle.link``, ``bittle.protocol``), so that the
driver is tested against the firmware's rules and not against itself.

Read from PetoiCamp/OpenCat 54da7b7 (NyBoard, ``N_250224``: src/io.h, src/reaction.h, src/skill.h, src/OpenCat.h)
and PetoiCamp/OpenCatEsp32 9cac32e (BiBoard, ``B10_250712``: src/moduleManager.h, src/reaction.h, src/skill.h):

- **The wire.** Bytes arrive at 115200 baud (10 bits a byte) into the UART receive buffer, 64 bytes on the
  NyBoard's AVR, 256 on the ESP32; bytes that arrive while it is full are lost.
- **Reading** (``read_serial()``): the first byte is the token; ``delay(1)``; then every byte waiting is taken,
  and more as they come, until the last byte taken is the terminator (``~`` after an upper-case token, ``\\n``
  after any other) or no byte came for ``SERIAL_TIMEOUT`` (5 ms NyBoard, 10 ms BiBoard; 200 ms,
  ``SERIAL_TIMEOUT_LONG``, after ``K`` and ``b``). Commands queued together are therefore read as one. Past the
  command buffer (``BUFF_LEN`` 467 NyBoard, 2507 BiBoard) the NyBoard prints ``OVF``, waits 500 ms, drops what
  is waiting, prints the token and runs ``kup``; the BiBoard prints ``Cmd Length: <n>OVF<token>`` and does the same.
  The NyBoard keeps a ``\\r`` before the ``\\n``; the BiBoard strips line ends and leading spaces of a lower-case
  command.
- **Running** (``reaction()``): the command after ``d`` (or ``c``) turns gyro balance back on and prints ``G``;
  the command after a pause prints ``p``. ``?`` model and version; ``L`` a blocking eased ``transform()`` to the
  first 16 angles (:mod:`sweep.trial.firmware`: the same rule the sweep and the replay's dry run use), echoed when
  done; ``k<posture>`` the same kind of move with one random protective shift on all joints (NyBoard -5..+4 deg,
  BiBoard -3..+2), echoed ``k``; ``k<gait>`` and ``K`` (a skill array) are played by the board on its own (the
  :class:`Motion` plays them); an unknown skill prints ``?<name>`` and ``k``; ``d`` the ``rest`` posture, servos
  off, balance off, prints ``g`` then ``d``; ``i``/``I`` (simultaneous) and ``m``/``M`` (sequential) indexed
  moves; ``j`` the commanded angles (a row of indices, then the angles); ``v`` pitch and roll; ``p`` pause
  (``P``) and resume; any other token is echoed as it came.
- **Gyro balance, by firmware.** NyBoard from 230305 and BiBoard before 241101: ``G`` toggles balance and echoes
  ``G`` (on) or ``g`` (off), ``g`` toggles gyro fineness (echo ``G`` fine, ``g`` coarse). NyBoard before 230305:
  no ``G`` (an unknown token, echoed), ``g`` toggles the gyro. BiBoard from 241101: ``g`` alone toggles balance;
  ``g`` + letters: ``b``/``B`` balance off/on, ``f``/``F`` fineness, ``?`` prints
  ``Gyro state: Balance-<0|1> Print-0 Frequency-<0|1>`` (241101-241104 print it after any letters).

Times are board seconds (a float clock the caller owns: ``time.monotonic()`` for the fake board, the virtual
Bittle's scaled clock for the virtual one). The board never reads a clock: :meth:`Board.run` does everything due by
the time it is given, so what it does depends on when bytes arrived, not on when the caller got round to it.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from sweep.trial import firmware
from sweep.trial.onboard import BUFFER_BYTES, K_GAP_MS, MIRROR_P, mirror, posture_shift

from .postures import POSTURES, UNSHIFTED, posture

BYTE_S = 10 / firmware.BAUD
"""s on the wire per byte at 115200 baud, 8N1."""
FRAME_BYTES = firmware.FRAME_BYTES
N_JOINTS = 16
L_SPEED = firmware.TRANSFORM_SPEED
"""deg of maxDiff per pass of an ``L`` frame's and a posture's ``transform()`` (``transformSpeed`` 2)."""
INDEXED_SPEED = 4.0
"""``transform(targetFrame, 1, 4)`` after an indexed move (``i``, ``I``, ``m``, ``M``: src/reaction.h)."""
OVERFLOW_WAIT_S = {"nyboard": 0.5, "biboard": 0.75}
"""s the board is busy after an overflow: NyBoard ``delay(500)``; BiBoard ``beep(5, 100, 50, 5)`` (5 x 150 ms)."""
COMMAND_MOVES = ("L", "k", "d", "c")
"""Commands whose move starts when the host wrote them (or when the board was free): see ``Board._transform``."""
REPORT_TOKEN = "@"
"""Not an OpenCat token on either board (a real board echoes it): the virtual Bittle answers it with its report."""
BOOT_LINES = ("k", "* Start *")
"""The first lines the firmware prints when it boots (src/OpenCat.h ``initRobot()``), before model and version."""
READY = "Ready!"


@dataclass(frozen=True)
class BoardRules:
    """What differs between the two boards' firmware; see the module docstring for the sources."""

    name: str  # "nyboard" | "biboard", the names of sweep.trial.firmware
    uart_bytes: int  # UART receive buffer
    gap_s: float  # SERIAL_TIMEOUT
    long_gap_s: float  # SERIAL_TIMEOUT_LONG (K, b)
    buffer_bytes: int  # BUFF_LEN
    skill_data_echo: str  # the echo of a K upload
    strips_line_ends: bool  # BiBoard: \r, \n and leading spaces of a lower-case command are dropped
    resets_on_open: bool  # NyBoard: opening the port resets it (DTR), the banner comes after the boot
    motion: firmware.BoardModel  # the L move's timing (sweep.trial.firmware)


# K's echo: T_SKILL_DATA becomes T_SKILL before the echo on the NyBoard (OpenCat src/reaction.h), not on the BiBoard
LONG_GAP_S = K_GAP_MS / 1000.0
NYBOARD = BoardRules("nyboard", 64, 0.005, LONG_GAP_S, BUFFER_BYTES["nyboard"], "k", False, True, firmware.NYBOARD)
BIBOARD = BoardRules("biboard", 256, 0.010, LONG_GAP_S, BUFFER_BYTES["biboard"], "K", True, False, firmware.BIBOARD)
RULES = {"N": NYBOARD, "B": BIBOARD}

_VERSION = re.compile(r"([NB])[A-Z0-9]*?_?(\d{6})")


@dataclass(frozen=True)
class Identity:
    """What the board says it is (``?``) and the firmware rules that go with it."""

    model: str  # e.g. "Bittle", "Bittle X"
    version: str  # e.g. "N_250224", "B10_241013"
    rules: BoardRules
    date: int  # YYMMDD from the version

    @classmethod
    def of(cls, model: str, version: str) -> Identity:
        """ValueError naming the format if ``version`` is not an OpenCat version string."""
        m = _VERSION.fullmatch(version)
        if m is None:
            raise ValueError(
                f"firmware version must read as OpenCat's: N or B, an optional revision, an optional _ and a YYMMDD "
                f"date (N_250224, N230305, B10_241013), got {version!r}"
            )
        return cls(model, version, RULES[m[1]], int(m[2]))

    @property
    def gyro_toggle(self) -> bool:
        """``G`` toggles balance (NyBoard from 230305, BiBoard before 241101)."""
        return (self.rules is NYBOARD and self.date >= 230305) or (self.rules is BIBOARD and self.date < 241101)


@dataclass(frozen=True)
class Faults:
    """Faults a board can be told to show (all off by default)."""

    answer_query: bool = True  # False: ``?`` is read and nothing is printed
    echo_frames: bool = True  # False: ``L`` frames run but are never echoed
    drop_echoes: frozenset[int] = frozenset()  # numbers (1-based) of the L frames whose echo is lost
    banner_after_s: float | None = None  # boot for this long (board s) before the banner; None: booted already
    boot_from_first_byte: bool = False  # the boot clock starts at the host's first byte (a boot late for the host)
    reset_after_frames: int | None = None  # the board resets after this many L frames (a brown-out)
    gb_ignored: bool = False  # BiBoard from 241101: ``gb``/``gB`` leave balance as it was (a firmware bug)
    uart_bytes: int | None = None  # a smaller receive buffer than the board's (one already partly full)
    gap_every_bytes: int | None = None  # a pause on the wire after every n bytes, as over Bluetooth
    gap_s: float = 0.0  # s of that pause

    def __post_init__(self) -> None:
        if self.uart_bytes is not None and self.uart_bytes < 1:
            raise ValueError(f"uart_bytes must be >= 1, got {self.uart_bytes}")
        if self.gap_every_bytes is not None and self.gap_every_bytes < 1:
            raise ValueError(f"gap_every_bytes must be >= 1, got {self.gap_every_bytes}")
        if not (math.isfinite(self.gap_s) and self.gap_s >= 0):
            raise ValueError(f"gap_s must be a finite number of seconds >= 0, got {self.gap_s!r}")


class Motion(Protocol):
    """What the board does to the servos, told in board time; the virtual Bittle's robot, or nothing (fake board).

    ``move`` is a blocking eased ``transform()`` of all 16 joints from the board's current angles to ``target``
    starting at ``t``; ``kind`` says what asked for it (``L`` a frame, ``k`` a posture, ``d`` the rest, ``boot``,
    ``i``/``m``/``I``/``M`` an indexed move, ``c``); the board has computed how long it takes.
    ``play`` starts a gait skill (period > 1) at ``t``, with the gyro's balance as the board has it then: the
    motion plays it on (and eases into it) until the next command; it returns the s the move into the gait takes
    (the echo waits for it). ``rest`` is ``d``'s end:
    servos off. ``angles`` is what the servos were last given (a gait changes them without the board's help),
    ``attitude`` the IMU's (pitch, roll) in deg, None without a body.
    """

    def move(self, t: float, target: np.ndarray, speed: float, kind: str) -> None: ...

    def play(self, t: float, skill: Skill, balance: bool) -> float: ...

    def rest(self, t: float) -> None: ...

    def angles(self, t: float) -> np.ndarray | None: ...

    def attitude(self) -> tuple[float, float] | None: ...


@dataclass(frozen=True)
class Skill:
    """A skill as the firmware stores it: ``period`` (> 1: a gait of that many frames), expected roll and pitch,
    ``angle_ratio``, and the frames (period, 8) of joints 8-15, deg, the ratio applied; ``name`` is ``k``'s or
    ``tmp`` for an upload."""

    name: str
    period: int
    roll: int
    pitch: int
    angle_ratio: int
    frames: np.ndarray


def encode_lines(lines: list[str]) -> bytes:
    """Lines as the firmware prints them (``PTL``): each ended by ``\\r\\n``."""
    return b"".join(text.encode("latin-1", "replace") + b"\r\n" for text in lines)


def skill_of_array(name: str, array: list[int] | bytes) -> Skill | str:
    """A gait skill from the firmware's skill array ``{period, roll, pitch, angleRatio, frames...}`` (int8), or
    why it is not one (a text for the board to print)."""
    values = [b - 256 if b > 127 else b for b in array] if isinstance(array, bytes) else list(array)
    if len(values) < 4:
        return f"skill array of {len(values)} bytes, shorter than its 4-byte header"
    period, roll, pitch, ratio = values[:4]
    if period <= 1:
        return f"skill period {period}: only gaits (period > 1) are played"
    need = 4 + period * 8
    if len(values) < need:
        return f"skill array of {len(values)} bytes, a gait of {period} frames needs {need}"
    frames = np.array(values[4:need], dtype=int).reshape(period, 8) * max(ratio, 1)
    return Skill(name, period, roll, pitch, max(ratio, 1), frames)


class NoMotion:
    """A board with no servos behind it: the fake board's (the protocol without physics)."""

    def move(self, t: float, target: np.ndarray, speed: float, kind: str) -> None:
        pass

    def play(self, t: float, skill: Skill, balance: bool) -> float:
        return 0.0

    def rest(self, t: float) -> None:
        pass

    def angles(self, t: float) -> np.ndarray | None:
        return None

    def attitude(self) -> tuple[float, float] | None:
        return None


@dataclass
class Message:
    """One command the board read."""

    t: float  # board time it was read (complete), s
    token: str
    args: bytes  # without the terminator
    gyro_on: bool  # gyro balance state when it was read
    frames: int = 0  # L commands: how many 18-byte frames were read together as this one
    skill: list[int] | None = None  # K commands: the skill array as int8 values


@dataclass
class Counters:
    """What the board received and did, for the report."""

    bytes_received: int = 0
    lost_bytes: int = 0  # arrived while the UART buffer was full
    frames_received: int = 0  # L frames whose bytes reached the command buffer (merged ones included)
    frames_played: int = 0  # L commands run as moves
    frames_merged: int = 0  # L frames read inside another's command, never run
    frames_cut_short: int = 0  # L commands with fewer than 16 angles (a gap or lost bytes cut them)
    host_wait_s: float = 0.0  # board s between an L frame's echo and the host's next frame: the host's latency,
    # and its wait for a frame to fall due when the board was ready before the plan's next one
    echoes_dropped: int = 0
    overflows: int = 0
    unknown_tokens: int = 0
    unknown_skills: int = 0
    resets: int = 0


@dataclass
class _Read:
    """A command being read: the token and what followed it."""

    token: str
    started: float  # when the token was taken
    timeout: float
    sent: float  # when the host wrote the token (its arrival less a byte's time on the wire)
    cmd: bytearray = field(default_factory=bytearray)
    last: float = 0.0  # lastSerialTime
    began: bool = False  # delay(1) is over and the first bytes were taken


class Board:
    """One OpenCat board: bytes in (:meth:`feed`), time passes (:meth:`run`), lines out (:meth:`output`)."""

    def __init__(
        self,
        identity: Identity,
        motion: Motion | None = None,
        faults: Faults | None = None,
        gyro_on: bool = True,
        seed: int = 0,
        start_t: float = 0.0,
        motion_model: firmware.BoardModel | None = None,
        gaits: Callable[[str], Skill | None] | None = None,
        extra: dict[str, Callable[[float, bytes], list[str]]] | None = None,
    ) -> None:
        """``motion_model`` replaces the board's own L timing (a measured pass time); ``gaits`` looks up the gait
        skills ``k<name>`` plays (None: the board knows only postures); ``extra`` answers tokens the firmware
        does not have (the virtual Bittle's report): token -> function(t, args) -> lines printed before its echo."""
        self.identity, self.rules = identity, identity.rules
        self.motion = motion if motion is not None else NoMotion()
        self.faults = faults = faults or Faults()
        self.model = motion_model or self.rules.motion
        self.gaits = gaits or (lambda name: None)
        self.extra = dict(extra or {})
        self.uart_capacity = faults.uart_bytes or self.rules.uart_bytes
        self.rng = np.random.default_rng(seed)
        self.gyro_on, self.fine = gyro_on, True
        self.after_rest = False  # the last command was d (or c): the next one turns balance on
        self.paused = False
        self.current = posture("rest")  # commanded angles (currentAng), deg
        self.playing: Skill | None = None  # the gait the board plays on its own
        self.messages: list[Message] = []
        self.move_s: list[float] = []  # duration of each L move, s
        self.counters = Counters()
        self.banner_t: float | None = None  # when the boot banner was last printed
        self.on_frame: Callable[[int], None] | None = None  # called with the L frame's number once it is read
        self.on_reset: Callable[[float], None] | None = None
        self.reboot_on_token: str | None = None  # a brown-out: the board resets once it has run this token (once)
        self._wire = bytearray()  # bytes on their way, not yet in the UART buffer
        self._wire_t: list[float] = []  # when each arrives
        self._uart = bytearray()
        self._uart_t: list[float] = []  # arrival time of each byte in _uart
        self._wire_free = start_t  # when the wire can carry the next byte
        self._wire_count = 0  # bytes carried (for the Bluetooth-like gaps)
        self._read: _Read | None = None
        self._busy_until = start_t
        self._sent = start_t  # when the host wrote the command being run
        self._move_began = start_t
        self._outbox: list[tuple[float, str]] = []
        self._frames = 0  # L commands read
        self._last_echo: float | None = None  # when the last L frame's echo was printed (None: the last was no L)
        self._booting_until: float | None = None
        self._boot_waits_first_byte = False
        if faults.banner_after_s is not None:
            self.boot(start_t, faults.banner_after_s, from_first_byte=faults.boot_from_first_byte)

    # ------------------------------------------------------------------------------------------ the host's side
    def feed(self, data: bytes, t: float) -> None:
        """Bytes the host wrote at ``t``: they arrive one after another at the baud rate (with the fault's pauses)
        and enter the UART buffer then; those that find it full are lost (see :meth:`_fill`)."""
        self.counters.bytes_received += len(data)
        at = max(t, self._wire_free)
        every = self.faults.gap_every_bytes
        for b in data:
            if every and self._wire_count and self._wire_count % every == 0:
                at += self.faults.gap_s
            self._wire_count += 1
            at += BYTE_S
            self._wire.append(b)
            self._wire_t.append(at)
        self._wire_free = at

    def _fill(self, t: float) -> None:
        """The bytes that arrived by ``t`` enter the UART buffer; past its capacity they are lost. Called at the
        times the firmware looks at the buffer, in time order, so the buffer fills only while the board is not
        reading (moving, booting, in a delay)."""
        n = 0
        while n < len(self._wire_t) and self._wire_t[n] <= t:
            n += 1
        for b, at in zip(self._wire[:n], self._wire_t[:n], strict=True):
            if len(self._uart) >= self.uart_capacity:
                self.counters.lost_bytes += 1
                continue
            self._uart.append(b)
            self._uart_t.append(at)
        del self._wire[:n]
        del self._wire_t[:n]

    def _first_arrival(self) -> float | None:
        if self._uart_t:
            return self._uart_t[0]
        return self._wire_t[0] if self._wire_t else None

    def take_output(self, t: float) -> list[tuple[float, str]]:
        """The lines printed by ``t``, in order, with the board time each was printed at."""
        due = sorted((item for item in self._outbox if item[0] <= t), key=lambda item: item[0])
        if due:
            self._outbox = [item for item in self._outbox if item[0] > t]
        return due

    def output(self, t: float) -> bytes:
        """The lines printed by ``t``, in order, each ended by ``\\r\\n``."""
        return encode_lines([text for _, text in self.take_output(t)])

    def next_due(self) -> float | None:
        """The next board time at which something happens without a new byte (None: nothing pending)."""
        times = [at for at, _ in self._outbox]
        if self._booting_until is not None:
            times.append(self._booting_until)
        if self._read is not None:
            times.append(self._read.last + self._read.timeout if self._read.began else self._read.started)
        elif self._first_arrival() is not None:
            times.append(max(self._first_arrival(), self._busy_until))
        return min(times) if times else None

    def settled(self, t: float) -> bool:
        """Idle at ``t``: nothing waiting to be read or run, not moving, every line printed."""
        return (
            not self._uart
            and not self._wire
            and self._read is None
            and t >= self._busy_until
            and self._booting_until is None
            and not any(at > t for at, _ in self._outbox)
        )

    @property
    def waiting(self) -> bool:
        """Bytes wait in the UART buffer or a command is being read."""
        return bool(self._uart) or bool(self._wire) or self._read is not None

    # ------------------------------------------------------------------------------------------ events
    def boot(self, t: float, boot_s: float, from_first_byte: bool = False) -> None:
        """A reset at ``t``: input dropped, balance on, the rest posture; the banner ``boot_s`` later (or
        ``boot_s`` after the host's first byte), and until then bytes wait unread."""
        self._fill(t)
        self._uart.clear()
        self._uart_t.clear()
        self._read = None
        self._outbox.clear()
        self.gyro_on, self.fine, self.after_rest, self.paused = True, True, False, False
        self.playing = None
        self.counters.resets += 1
        rest = posture("rest")
        # initRobot() (OpenCat src/OpenCat.h) leaves T_REST as the first token: reaction() moves to the rest
        # posture, then shutServos() (src/reaction.h, case T_REST)
        self.motion.move(t, rest, L_SPEED, "boot")
        self.motion.rest(t + float(firmware.frame_time_s(self.current, rest, self.model)))
        self.current = rest
        self._busy_until = t
        self._booting_until = t + boot_s
        self._boot_waits_first_byte = from_first_byte
        self._boot_s = boot_s
        if self.on_reset is not None:
            self.on_reset(t)

    def standing(self, name: str = "balance") -> None:
        """The board found holding a posture (set up before the host came: a BiBoard does not reset on open)."""
        self.current = posture(name)

    def rest_now(self, t: float) -> None:
        """What ``d`` does, without a host to answer: the rest posture and servos off (a client that left), once the
        board is free."""
        self._sent = max(t, self._busy_until)
        self._rest(self._sent, echo=False)

    # ------------------------------------------------------------------------------------------ the loop
    def run(self, t: float) -> None:
        """Do everything due by board time ``t``: the boot banner, reading commands, running them."""
        while True:
            if self._booting_until is not None:
                if self._boot_waits_first_byte:
                    first = self._first_arrival()
                    if first is None or first > t:
                        return
                    self._booting_until = first + self._boot_s
                    self._boot_waits_first_byte = False
                if t < self._booting_until:
                    return
                self._banner(self._booting_until)
                self._busy_until = max(self._busy_until, self._booting_until)  # bytes that waited are read now
                self._booting_until = None
            if self._read is None:
                first = self._first_arrival()
                if first is None:
                    return
                start = max(first, self._busy_until)
                if start > t:
                    return
                self._fill(start)
                if not self._uart:  # all lost
                    continue
                token = chr(self._uart.pop(0))
                arrived = self._uart_t.pop(0)
                long = token == "K" or token.lower() == "b"
                timeout = self.rules.long_gap_s if long else self.rules.gap_s
                self._read = _Read(token, start, timeout, sent=arrived - BYTE_S)
            done = self._advance_read(t)
            if done is None:
                return
            read, self._read = self._read, None
            if read is not None:
                self._sent = read.sent
                self._handle(read.token, bytes(read.cmd), done)

    def _take(self, until: float) -> bool:
        """Move the bytes that arrived by ``until`` into the command; False on an overflow (handled)."""
        r = self._read
        self._fill(until)
        n = 0
        while n < len(self._uart_t) and self._uart_t[n] <= until:
            n += 1
        limit = self.rules.buffer_bytes
        for i in range(n):
            if len(r.cmd) >= limit if self.rules is NYBOARD else len(r.cmd) > limit:
                del self._uart[:i]
                del self._uart_t[:i]
                self._overflow(until)
                return False
            r.cmd.append(self._uart[i])
        del self._uart[:n]
        del self._uart_t[:n]
        return True

    def _advance_read(self, t: float) -> float | None:
        """Go on reading the command up to ``t``; the time it was complete, or None if it is not yet."""
        r = self._read
        terminator = ord("~") if "A" <= r.token <= "Z" else ord("\n")
        if not r.began:
            at = r.started + self.model.read_s  # delay(1)
            if t < at:
                return None
            if not self._take(at):
                return None
            r.began, r.last = True, at
        while True:
            if r.cmd and r.cmd[-1] == terminator:
                return r.last
            deadline = r.last + r.timeout
            nxt = self._first_arrival()
            if nxt is not None and nxt < deadline:
                if nxt > t:
                    return None
                if not self._take(nxt):
                    return None
                r.last = nxt
                continue
            return deadline if t >= deadline else None

    def _overflow(self, t: float) -> None:
        """The command buffer is full: print it, wait, drop what waits, print the token, run ``kup``."""
        token = self._read.token
        size = len(self._read.cmd)
        self._read = None
        self.counters.overflows += 1
        wait = OVERFLOW_WAIT_S[self.rules.name]
        if self.rules is NYBOARD:
            self._say("OVF", t)
            self._say(token, t + wait)
        else:
            self._say(f"Cmd Length: {size}OVF{token}", t + wait)
        self._busy_until = t + wait
        self._drop_waiting(t + wait)
        self._sent = t + wait
        self._handle("k", b"up", t + wait)

    def _drop_waiting(self, t: float) -> None:
        self._fill(t)
        n = sum(1 for at in self._uart_t if at <= t)
        del self._uart[:n]
        del self._uart_t[:n]

    # ------------------------------------------------------------------------------------------ running a command
    def _say(self, text: str, t: float) -> None:
        self._outbox.append((t, text))

    def _banner(self, t: float) -> None:
        for line in (*BOOT_LINES, self.identity.model, self.identity.version, READY):
            self._say(line, t)
        self.banner_t = t

    def _transform(self, target: np.ndarray, t: float, kind: str, speed: float = L_SPEED) -> float:
        """A blocking eased move from the current angles to ``target``; when it is done.

        A command's own move (an ``L`` frame, a posture, the rest: ``speed`` L_SPEED) takes what the sweep's firmware
        model says a frame takes, :func:`sweep.trial.firmware.frame_time_s` (the wire, the read delay, the passes),
        from when the host wrote it or, if the board was busy then, from when it was free: the rule the sweep's
        board plant and the replay's dry run use, so the echo comes when the plant has finished the move. A move
        inside a command (an indexed move, at ``speed`` 4) takes its passes from ``t``.
        """
        now = self.motion.angles(t)
        start = self.current if now is None else now
        if speed == L_SPEED:
            begin = max(self._sent, self._busy_until) if kind in COMMAND_MOVES else t
            done = begin + float(firmware.frame_time_s(start, target, self.model))
            done = max(done, t)
        else:
            begin = t
            model = dataclasses.replace(self.model, speed_ratio=speed)
            done = t + float(firmware.move_time_s(start, target, model))
        self.motion.move(begin, target, speed, kind)
        self.playing = None
        self.current = np.asarray(target, dtype=int).copy()
        self._busy_until = done
        self._move_began = begin
        return done

    def _args(self, token: str, raw: bytes) -> bytes:
        if "A" <= token <= "Z":
            return raw[:-1] if raw.endswith(b"~") else raw
        args = raw[:-1] if raw.endswith(b"\n") else raw
        if self.rules.strips_line_ends:
            args = args.rstrip(b"\r\n").lstrip(b" ")
        return args

    def _handle(self, token: str, raw: bytes, t: float) -> None:
        self._dispatch(token, raw, t)
        if self.reboot_on_token == token:
            self.reboot_on_token = None
            self._reboot_after(max(t, self._busy_until))

    def _dispatch(self, token: str, raw: bytes, t: float) -> None:
        if token != "L":
            self._last_echo = None
        args = self._args(token, raw)
        message = Message(t, token, args, self.gyro_on)
        self.messages.append(message)
        if self.after_rest and token != "c":  # the command after a rest (or calibration) turns balance back on
            self.after_rest = False
            self.gyro_on = True
            self._say("G", t)
        if self.paused and token != "p":
            self.paused = False
            self._say("p", t)
        echo = self._gyro(token, args, t)
        if echo is not None:
            self._say(echo, t)
            return
        if token == "K":
            message.skill = [b - 256 if b > 127 else b for b in args]
        handler = {
            "?": self._query,
            "k": self._skill,
            "K": self._skill_data,
            "d": lambda a, at: self._rest(at),
            "L": lambda a, at: self._frame(a, raw, at, message),
            "i": lambda a, at: self._indexed_ascii(token, a, at),
            "m": lambda a, at: self._indexed_ascii(token, a, at),
            "I": lambda a, at: self._indexed_binary(token, a, at),
            "M": lambda a, at: self._indexed_binary(token, a, at),
            "j": self._joints,
            "v": self._attitude,
            "p": self._pause,
            "c": self._calibrate,
            "s": lambda a, at: self._say("saved", at) or self._say("s", at),
            "a": lambda a, at: self._say("aborted", at) or self._say("a", at),
        }.get(token)
        if handler is not None:
            handler(args, t)
        elif token in self.extra:
            for line in self.extra[token](t, args):
                self._say(line, t)
            self._say(token, t)
        else:
            self.counters.unknown_tokens += 1
            self._say(token, t)  # reaction(): the default case, then the echo of the token as it came

    def _reboot_after(self, t: float) -> None:
        """A reset once the command is done at ``t``: what it printed by then is printed, then the banner."""
        said = [item for item in self._outbox if item[0] <= t]
        self.boot(t, 0.0)
        self._outbox = said + self._outbox

    def _gyro(self, token: str, args: bytes, t: float) -> str | None:
        """Gyro commands by firmware; the echo, or None if ``token`` is not a gyro command here."""
        ident = self.identity
        if ident.gyro_toggle:
            if token == "G":
                self.gyro_on = not self.gyro_on
                return "G" if self.gyro_on else "g"
            if token == "g":  # fineness, whatever the arguments
                self.fine = not self.fine
                return "G" if self.fine else "g"
            return None
        if self.rules is NYBOARD:  # before the G token: g toggles the gyro
            if token == "g":
                self.gyro_on = not self.gyro_on
                return "G" if self.gyro_on else "g"
            return None
        if token != "g":
            return None
        if not args:
            self.gyro_on = not self.gyro_on
            return "G" if self.gyro_on else "g"
        echo = "g"
        text = args.decode("latin-1")
        for c in text:
            if c in "bB" and not self.faults.gb_ignored:
                self.gyro_on = c == "B"
            elif c in "fF":
                self.fine = c == "F"
                echo = "G" if self.fine else "g"
        if "?" in text or ident.date < 241105:
            self._say(f"Gyro state: Balance-{int(self.gyro_on)} Print-0 Frequency-{int(self.fine)}", t)
        return echo

    def _query(self, args: bytes, t: float) -> None:
        if not self.faults.answer_query:
            return
        self._say(self.identity.model, t)
        self._say(self.identity.version, t)
        self._say("?", t)

    def _skill(self, args: bytes, t: float) -> None:
        name = args.decode("latin-1")
        if name in POSTURES:
            target = posture(name).astype(float)
            if name not in UNSHIFTED:
                target = np.trunc(target + posture_shift(self.rules.name, self.rng))
            done = self._transform(target.astype(int), t, "k")
            self._say("k", done)
            return
        right = name.endswith("R")  # a right turn is the left one mirrored (lookupAddressByName, mirror())
        skill = self.gaits(name[:-1] + "L" if right else name)
        if skill is None:
            self.counters.unknown_skills += 1
            self._say(f"?{name}", t)  # lookupAddressByName(): key not found
            self._say("k", t)
            return
        if right or (not name.endswith("L") and self.rng.random() < MIRROR_P[self.rules.name]):
            frames, (roll, pitch) = mirror(skill.frames, (skill.roll, skill.pitch))
            skill = dataclasses.replace(skill, name=name, frames=frames, roll=int(roll), pitch=int(pitch))
        self._play(skill, t, "k")

    def _play(self, skill: Skill, t: float, echo: str) -> None:
        into = self.motion.play(max(t, self._busy_until), skill, self.gyro_on)
        t = max(t, self._busy_until)
        self.current = self.current.copy()
        self.current[8:16] = np.rint(skill.frames[0]).astype(int)  # where the gait starts (its later frames are the
        self.playing = skill  # motion's: the next move's time is reckoned from here)
        self._busy_until = t + into
        self._say(echo, t + into)

    def _skill_data(self, args: bytes, t: float) -> None:
        skill = skill_of_array("tmp", args)
        if isinstance(skill, str):
            self._say(skill, t)
            self._say(self.rules.skill_data_echo, t)
            return
        self._play(skill, t, self.rules.skill_data_echo)

    def _rest(self, t: float, echo: bool = True) -> None:
        target = np.trunc(posture("rest") + posture_shift(self.rules.name, self.rng)).astype(int)
        done = self._transform(target, t, "d")
        self.motion.rest(done)
        self.gyro_on = False
        self.after_rest = True
        if echo:
            self._say("g", done)
            self._say("d", done)

    def _frame(self, args: bytes, raw: bytes, t: float, message: Message) -> None:
        c = self.counters
        frames = max(1, (1 + len(raw)) // FRAME_BYTES)
        message.frames = frames
        c.frames_received += frames
        c.frames_merged += frames - 1
        c.frames_played += 1
        angles = [b - 256 if b > 127 else b for b in args[:N_JOINTS]]
        if len(angles) < N_JOINTS:
            c.frames_cut_short += 1
        target = np.array(angles + list(self.current[len(angles) :]), dtype=int)
        if self._last_echo is not None:
            c.host_wait_s += max(0.0, self._sent - self._last_echo)
        done = self._transform(target, t, "L")
        self.move_s.append(done - self._move_began)
        self._last_echo = done
        self._frames += 1
        n = self._frames
        if self.on_frame is not None:
            self.on_frame(n)
        if self.faults.reset_after_frames is not None and n == self.faults.reset_after_frames:
            self.boot(t, 0.0)  # a brown-out: the board restarts at once and prints its banner
            return
        if not self.faults.echo_frames or n in self.faults.drop_echoes:
            c.echoes_dropped += 1
            return
        self._say("L", done)

    def _indexed_ascii(self, token: str, args: bytes, t: float) -> None:
        numbers = [int(v) for v in re.findall(rb"-?\d+", args)]
        self._indexed(list(zip(numbers[::2], numbers[1::2], strict=False)), t, token)

    def _indexed_binary(self, token: str, args: bytes, t: float) -> None:
        values = [b - 256 if b > 127 else b for b in args]
        self._indexed(list(zip(values[::2], values[1::2], strict=False)), t, token)

    def _indexed(self, pairs: list[tuple[int, int]], t: float, token: str) -> None:
        target = self.current.copy()
        done = t
        for joint, angle in pairs:
            if 0 <= joint < N_JOINTS:
                target[joint] = angle
                if token in "mM":  # sequential: one joint at a time
                    done = self._transform(target.copy(), done, token)
        if pairs:
            done = self._transform(target, done, token, INDEXED_SPEED)
        self._say(token, done)

    def _joints(self, args: bytes, t: float) -> None:
        now = self.motion.angles(t)
        angles = self.current if now is None else np.rint(now).astype(int)
        text = args.decode("latin-1").strip()
        if text.lstrip("-").isdigit() and 0 <= int(text) < N_JOINTS:
            self._say(f"={angles[int(text)]}", t)
        else:
            self._say("=" + "".join(f"{i}\t" for i in range(N_JOINTS)), t)
            self._say("".join(f"{int(a)},\t" for a in angles), t)
        self._say("j", t)

    def _attitude(self, args: bytes, t: float) -> None:
        imu = self.motion.attitude()
        pitch, roll = imu if imu is not None else (0.0, 0.0)
        self._say(f"{pitch:.5f}\t{roll:.5f}", t)  # print6Axis(): ypr[1], ypr[2]
        self._say("v", t)

    def _pause(self, args: bytes, t: float) -> None:
        if self.paused:  # resumed (printed "p" above when it was paused)
            return
        self.paused = True
        self.playing = None
        self.motion.rest(t)  # pwm.shutServos()
        self._say("P", t)

    def _calibrate(self, args: bytes, t: float) -> None:
        self.gyro_on = False
        self.after_rest = True
        numbers = [int(v) for v in re.findall(rb"-?\d+", args)]
        done = self._transform(posture("calib"), t, "c") if not numbers else t
        self._say("c", done)


__all__ = [
    "BIBOARD",
    "NYBOARD",
    "REPORT_TOKEN",
    "Board",
    "BoardRules",
    "Counters",
    "Faults",
    "Identity",
    "Message",
    "Motion",
    "NoMotion",
    "Skill",
    "skill_of_array",
]
