"""What differs between the two boards' firmware, and the plain data the virtual board reads and reports.

The board (:mod:`bittle.virtual.board`) reads bytes as the firmware's ``read_serial()`` does, and runs commands as
its ``reaction()`` does (:mod:`bittle.virtual.reaction`); this module holds the rules, the identity and the faults
it is built from, the skills it plays and what it counts. Firmware numbers come from :mod:`opencat`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from opencat import motion
from opencat.boards import BIBOARD, BUFFER_BYTES, LONG_GAP_S, NYBOARD, SERIAL_GAP_S, UART_BYTES
from opencat.protocol import SKILL_DATA_ECHO, int8_values
from opencat.versions import VERSION, FirmwareVersion, parse_version

INDEXED_SPEED = 4.0
"""``transform(targetFrame, 1, 4)`` after an indexed move (``i``, ``I``, ``m``, ``M``: src/reaction.h)."""
OVERFLOW_WAIT_S = {NYBOARD: 0.5, BIBOARD: 0.75}
"""s the board is busy after an overflow: NyBoard ``delay(500)``; BiBoard ``beep(5, 100, 50, 5)`` (5 x 150 ms)."""
COMMAND_MOVES = ("L", "k", "d", "c")
"""Commands whose move starts when the host wrote them (or when the board was free): see ``Reactions._transform``."""
REPORT_TOKEN = "@"
"""Not an OpenCat token on either board (a real board echoes it): the virtual Bittle answers it with its report."""


@dataclass(frozen=True)
class BoardRules:
    """What differs between the two boards' firmware (opencat.boards), as the virtual board reads it."""

    name: str  # opencat.boards.NYBOARD | BIBOARD
    uart_bytes: int  # UART receive buffer
    gap_s: float  # SERIAL_TIMEOUT
    long_gap_s: float  # SERIAL_TIMEOUT_LONG (K, b)
    buffer_bytes: int  # BUFF_LEN
    skill_data_echo: str  # the echo of a K upload
    strips_line_ends: bool  # BiBoard: \r, \n and leading spaces of a lower-case command are dropped
    resets_on_open: bool  # NyBoard: opening the port resets it (DTR), the banner comes after the boot
    motion: motion.BoardModel  # the L move's timing (opencat.motion)

    @classmethod
    def of(cls, board: str, strips_line_ends: bool, resets_on_open: bool, model: motion.BoardModel) -> BoardRules:
        return cls(
            board,
            UART_BYTES[board],
            SERIAL_GAP_S[board],
            LONG_GAP_S,
            BUFFER_BYTES[board],
            SKILL_DATA_ECHO[board],
            strips_line_ends,
            resets_on_open,
            model,
        )


NYBOARD_RULES = BoardRules.of(NYBOARD, strips_line_ends=False, resets_on_open=True, model=motion.NYBOARD_MOVE)
BIBOARD_RULES = BoardRules.of(BIBOARD, strips_line_ends=True, resets_on_open=False, model=motion.BIBOARD_MOVE)
RULES = {NYBOARD: NYBOARD_RULES, BIBOARD: BIBOARD_RULES}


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
        parsed = parse_version(version) if VERSION.fullmatch(version) else None
        if parsed is None:
            raise ValueError(
                f"firmware version must read as OpenCat's: N or B, an optional revision, an optional _ and a YYMMDD "
                f"date (N_250224, N230305, B10_241013), got {version!r}"
            )
        return cls(model, version, RULES[parsed.board], parsed.date)

    @property
    def firmware(self) -> FirmwareVersion:
        return FirmwareVersion(self.version, self.rules.name, self.date)

    @property
    def gyro_toggle(self) -> bool:
        """``G`` toggles balance (opencat.versions.FirmwareVersion.gyro_toggle)."""
        return self.firmware.gyro_toggle


@dataclass(frozen=True)
class Faults:
    """Faults a board can be told to show (all off by default)."""

    answer_query: bool = True  # False: ``?`` is read and nothing is printed
    echo_frames: bool = True  # False: ``L`` frames run but are never echoed
    drop_echoes: frozenset[int] = frozenset()  # numbers (1-based) of the L frames whose echo is lost
    banner_after_s: float | None = None  # boot for this long (board s) before the banner; None: booted already
    boot_from_first_byte: bool = False  # the boot clock starts at the host's first byte (a boot late for the host)
    reset_after_frames: int | None = None  # the board resets after this many L frames (a brown-out)
    gb_ignored: bool = False  # a BiBoard with gb/gB: ``gb``/``gB`` leave balance as it was (a firmware bug)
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

    def play(self, t: float, skill: StoredSkill, balance: bool) -> float: ...

    def rest(self, t: float) -> None: ...

    def angles(self, t: float) -> np.ndarray | None: ...

    def attitude(self) -> tuple[float, float] | None: ...


@dataclass(frozen=True)
class StoredSkill:
    """A skill as the firmware stores it: ``period`` (> 1: a gait of that many frames), expected roll and pitch,
    ``angle_ratio``, and the frames (period, 8) of joints 8-15, deg, the ratio applied; ``name`` is ``k``'s or
    ``tmp`` for an upload."""

    name: str
    period: int
    roll: int
    pitch: int
    angle_ratio: int
    frames: np.ndarray


# The emulator's own reader of a K payload, kept apart from opencat.skills.read_table as an oracle in the tests.
def skill_of_array(name: str, array: list[int] | bytes) -> StoredSkill | str:
    """A gait skill from the firmware's skill array ``{period, roll, pitch, angleRatio, frames...}`` (int8), or
    why it is not one (a text for the board to print)."""
    values = int8_values(array) if isinstance(array, bytes) else list(array)
    if len(values) < 4:
        return f"skill array of {len(values)} bytes, shorter than its 4-byte header"
    period, roll, pitch, ratio = values[:4]
    if period <= 1:
        return f"skill period {period}: only gaits (period > 1) are played"
    need = 4 + period * 8
    if len(values) < need:
        return f"skill array of {len(values)} bytes, a gait of {period} frames needs {need}"
    frames = np.array(values[4:need], dtype=int).reshape(period, 8) * max(ratio, 1)
    return StoredSkill(name, period, roll, pitch, max(ratio, 1), frames)


class NoMotion:
    """A board with no servos behind it: the fake board's (the protocol without physics)."""

    def move(self, t: float, target: np.ndarray, speed: float, kind: str) -> None:
        pass

    def play(self, t: float, skill: StoredSkill, balance: bool) -> float:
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
