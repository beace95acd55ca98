"""The OpenCat serial protocol as pure functions: command bytes, the ``L`` joint frame, echo and reply parsing.

Facts (OpenCat firmware: PetoiCamp/OpenCat for the NyBoard, PetoiCamp/OpenCatEsp32 for the BiBoard):
- The first byte of a message is its token. Lower-case (and symbol) tokens take ASCII arguments and end with
  ``\\n``; the NyBoard strips ``\\n`` but not ``\\r``, so ``\\r`` must never be sent. Upper-case tokens take binary
  int8 arguments (two's complement) and end with ``~`` (byte 126); without a terminator the firmware closes a
  message after a gap of 5 ms (NyBoard) or 10 ms (BiBoard) between bytes (``SERIAL_TIMEOUT``, src/OpenCat.h).
- After each command the firmware prints the token and ``\\r\\n`` (the echo). ``?`` prints the model (``Bittle``,
  ``Bittle X``) and the firmware version (``N_250224`` or ``N230305`` on a NyBoard, ``B10_241013`` on a BiBoard)
  before its echo.
- ``L`` + 16 int8 angles (joints 0-15, whole degrees) + ``~``: 18 bytes, no beep. It is not applied at once: the
  board runs a blocking, cosine-eased move from its current angles (``transform()``, src/motion.h; timing in
  :mod:`sweep.trial.firmware`) and echoes ``L`` when the move is done.
- Gyro balance depends on the board and the firmware date (see :func:`gyro_method`): ``G`` toggles it and echoes
  ``G`` (now on) or ``g`` (now off) on a NyBoard since 2023-03 and on a BiBoard before 241101; a BiBoard from 241101
  takes ``gb`` (off) and prints its ``Gyro state`` line when ``?`` follows (``gb?``). ``d`` (rest) turns balance
  off and the command after ``d`` turns it back on (the firmware then prints ``G``).
No I/O here: :mod:`bittle.link` owns the port.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from sweep.trial.firmware import MAX_BINARY_ANGLE, N_JOINTS

BAUD = 115200
"""NyBoard V1 and BiBoard (8N1); the old NyBoard V0 used 57600 and is not supported."""
TERMINATOR = b"~"
LINE_END = b"\n"
FRAME_LENGTH = 1 + N_JOINTS + 1
"""Bytes of an ``L`` frame: token, 16 angles, terminator."""

FRAME_TOKEN = "L"
QUERY_TOKEN = "?"
SKILL_TOKEN = "k"
REST_TOKEN = "d"
GYRO_TOGGLE_TOKEN = "G"  # NyBoard since 2023-03, BiBoard before 241101: toggles balance
GYRO_BIBOARD_TOKEN = "g"  # BiBoard from 241101: ``gb`` off, ``gB`` on, ``?`` prints the state
GYRO_ON_ECHO = "G"
GYRO_OFF_ECHO = "g"
READY_BANNER = "Ready!"
"""The last line of the NyBoard's boot banner, a few seconds after the port opens (the board resets on open)."""
OVERFLOW = "OVF"
"""Printed by the firmware when its input buffer overflows (467 bytes NyBoard, 2507 BiBoard)."""

NYBOARD = "NyBoard"
BIBOARD = "BiBoard"
_VERSION = re.compile(r"^(?P<letter>[NB])(?P<revision>[A-Z0-9]*?)_?(?P<date>\d{6})$")
"""Firmware version: a board letter (N NyBoard, B BiBoard), an optional revision (``10``), an optional ``_`` and a
YYMMDD date: ``N_250224``, ``N230305`` (NyBoard strings before 2023-03 have no ``_``), ``B10_241013``."""
NYBOARD_G_SINCE = 230305
"""YYMMDD: the NyBoard's ``G`` balance toggle came with firmware ``N230305`` (OpenCat commit of 2023-03-08, whose
version string kept that date); older NyBoard firmware has only ``g``, a gyro toggle with other echoes."""
BIBOARD_GB_SINCE = 241101
"""YYMMDD: from BiBoard firmware ``B*_241101`` (OpenCatEsp32 src/reaction.h) ``g`` takes sub-commands (``gb`` balance
off); before it ``G`` toggles balance and ``g`` toggles gyro *fineness* (also echoing ``g``)."""
GYRO_STATE_PREFIX = "Gyro state:"
_GYRO_STATE = re.compile(r"Balance-\s*(?P<on>[01])")
"""``Gyro state: Balance-0 Print-0 Frequency-1`` (OpenCatEsp32 src/reaction.h, ``case T_GYRO``)."""


def ascii_command(token: str, args: str = "") -> bytes:
    """A lower-case or symbol token with ASCII arguments, ended by ``\\n`` (e.g. ``kbalance``, ``?``, ``d``)."""
    if len(token) != 1 or token.isupper():
        raise ValueError(f"an ASCII command needs a one-character lower-case or symbol token, got {token!r}")
    text = token + args
    if "\r" in text or "\n" in text or not text.isascii():
        raise ValueError(f"command text must be ASCII without line breaks (the firmware keeps \\r), got {text!r}")
    return text.encode("ascii") + LINE_END


def binary_command(token: str, values: Sequence[int] = ()) -> bytes:
    """An upper-case token with int8 arguments (two's complement), ended by ``~``; |value| <= 125."""
    if len(token) != 1 or not token.isupper():
        raise ValueError(f"a binary command needs a one-letter upper-case token, got {token!r}")
    out = bytearray(token.encode("ascii"))
    for i, v in enumerate(values):
        if isinstance(v, bool) or int(v) != v:
            raise ValueError(f"{token} argument {i} must be a whole number of degrees, got {v!r}")
        if not -MAX_BINARY_ANGLE <= v <= MAX_BINARY_ANGLE:
            raise ValueError(
                f"{token} argument {i} must be within +-{MAX_BINARY_ANGLE} (126 is the terminator '~'), got {v}"
            )
        out.append(int(v) & 0xFF)
    return bytes(out) + TERMINATOR


def joint_frame(angles: Sequence[int]) -> bytes:
    """The ``L`` frame setting joints 0-15 to ``angles`` (whole degrees, |angle| <= 125): 18 bytes."""
    if len(angles) != N_JOINTS:
        raise ValueError(f"an L frame holds {N_JOINTS} joint angles (joints 0-15), got {len(angles)}")
    return binary_command(FRAME_TOKEN, angles)


def frame_angles(frame: bytes) -> tuple[int, ...]:
    """The 16 angles (deg) of an ``L`` frame made by :func:`joint_frame`; ValueError if it is not one."""
    if len(frame) != FRAME_LENGTH or frame[:1] != FRAME_TOKEN.encode() or frame[-1:] != TERMINATOR:
        raise ValueError(f"an L frame is {FRAME_LENGTH} bytes 'L' + 16 int8 + '~', got {frame!r}")
    return tuple(b - 256 if b > 127 else b for b in frame[1:-1])


QUERY = ascii_command(QUERY_TOKEN)
BALANCE = ascii_command(SKILL_TOKEN, "balance")
REST = ascii_command(REST_TOKEN)
GYRO_TOGGLE = binary_command(GYRO_TOGGLE_TOKEN)
GYRO_ON_QUERY_BIBOARD = ascii_command(GYRO_BIBOARD_TOKEN, "B?")
"""``gB?``: balance on, then print the state (the skill replay with ``robot.board.balance: true``)."""
GYRO_OFF_QUERY_BIBOARD = ascii_command(GYRO_BIBOARD_TOKEN, "b?")
"""``gb?``: balance off, then print the state. From 241105 the state line needs the ``?``; 241101-241104 print it
after every ``g`` sub-command and ignore the ``?`` (OpenCatEsp32 src/reaction.h history)."""


def echo_token(command: bytes) -> str:
    """The line the firmware prints once it has run ``command``: its token."""
    return command[:1].decode("ascii")


class LineBuffer:
    """Bytes from the board split into lines (``\\r\\n`` or ``\\n``), ``\\r`` and blanks dropped."""

    def __init__(self) -> None:
        self._pending = b""

    def feed(self, data: bytes) -> list[str]:
        """Complete lines in ``data`` (with what was left over before); a partial line waits for more."""
        *lines, self._pending = (self._pending + data).split(b"\n")
        return [t for t in (line.rstrip(b"\r").decode("ascii", "replace").strip() for line in lines) if t]


@dataclass(frozen=True)
class FirmwareVersion:
    text: str  # as printed, e.g. "B10_241013"
    board: str  # NYBOARD or BIBOARD
    date: int  # YYMMDD, e.g. 241013


def parse_version(version: str) -> FirmwareVersion | None:
    """The board and date of a firmware version line (``N_250224``, ``N230305``, ``B10_241013``); None if not one."""
    text = version.strip()
    m = _VERSION.match(text)
    if m is None:
        return None
    return FirmwareVersion(text=text, board={"N": NYBOARD, "B": BIBOARD}[m["letter"]], date=int(m["date"]))


def board_of(version: str) -> str | None:
    """NYBOARD or BIBOARD from a firmware version line; None if it is not a version."""
    parsed = parse_version(version)
    return None if parsed is None else parsed.board


GYRO_TOGGLE_METHOD = "toggle G"
GYRO_SET_METHOD = "gb?"


def gyro_method(version: FirmwareVersion) -> str | None:
    """How to turn gyro balance off on this firmware: GYRO_TOGGLE_METHOD, GYRO_SET_METHOD, or None (no safe way).

    NyBoard from NYBOARD_G_SINCE and BiBoard before BIBOARD_GB_SINCE: ``G`` toggles; BiBoard from BIBOARD_GB_SINCE:
    ``gb?``. A NyBoard before NYBOARD_G_SINCE has no balance toggle whose echo can be trusted.
    """
    if version.board == BIBOARD:
        return GYRO_SET_METHOD if version.date >= BIBOARD_GB_SINCE else GYRO_TOGGLE_METHOD
    return GYRO_TOGGLE_METHOD if version.date >= NYBOARD_G_SINCE else None


def gyro_balance_state(line: str) -> bool | None:
    """True (on) or False (off) from a ``Gyro state: Balance-<0|1> ...`` line; None for any other line."""
    if not line.startswith(GYRO_STATE_PREFIX):
        return None
    m = _GYRO_STATE.search(line)
    return None if m is None else m["on"] == "1"


def parse_query_reply(lines: Sequence[str]) -> tuple[str, str] | None:
    """(model, version) from the lines printed after ``?`` (its echo ``?`` and stray lines ignored); None if absent.

    The version is the first line that reads as one; the model is the line just before it.
    """
    text = [line for line in lines if line != QUERY_TOKEN]
    for i, line in enumerate(text):
        if board_of(line) is not None and i > 0:
            return text[i - 1], line
    return None
