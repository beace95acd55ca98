"""The OpenCat serial protocol as pure functions: command bytes, the ``L`` joint frame, echo and reply parsing.

Facts (OpenCat firmware, NyBoard and BiBoard):
- The first byte of a message is its token. Lower-case (and symbol) tokens take ASCII arguments and end with
  ``\\n``; the NyBoard strips ``\\n`` but not ``\\r``, so ``\\r`` must never be sent. Upper-case tokens take binary
  int8 arguments (two's complement) and end with ``~`` (byte 126); without a terminator the firmware closes a
  message after a gap of about 5 ms (NyBoard) or 10 ms (BiBoard) between bytes.
- After each command the firmware prints the token and ``\\r\\n`` (the echo). ``?`` prints the model (``Bittle``,
  ``Bittle X``) and the firmware version (``N_250224`` on a NyBoard, ``B10_241013`` on a BiBoard) before its echo.
- ``L`` + 16 int8 angles (joints 0-15, whole degrees) + ``~`` sets every joint at once: 18 bytes, silent.
- Gyro balance: NyBoard ``G`` toggles it and echoes ``G`` (now on) or ``g`` (now off); BiBoard ``gb`` turns it off.
  ``d`` (rest) turns it off and the command after ``d`` turns it back on (the firmware then prints ``G``).
No I/O here: :mod:`bittle.link` owns the port.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

BAUD = 115200
"""NyBoard V1 and BiBoard (8N1); the old NyBoard V0 used 57600 and is not supported."""
N_JOINTS = 16
"""Joints of an ``L`` frame: 0 head pan, 1 head tilt, 2 tail, 3-7 unused on a Bittle, 8-11 shoulders, 12-15 knees."""
MAX_BINARY_ANGLE = 125
"""deg; the largest |angle| in a binary frame: 126 is the terminator ``~`` and would cut the frame short."""
TERMINATOR = b"~"
LINE_END = b"\n"
FRAME_LENGTH = 1 + N_JOINTS + 1
"""Bytes of an ``L`` frame: token, 16 angles, terminator."""

FRAME_TOKEN = "L"
QUERY_TOKEN = "?"
SKILL_TOKEN = "k"
REST_TOKEN = "d"
GYRO_TOGGLE_TOKEN = "G"  # NyBoard (firmware since 2023-03)
GYRO_BIBOARD_TOKEN = "g"  # BiBoard: ``gb`` off, ``gB`` on
GYRO_ON_ECHO = "G"
GYRO_OFF_ECHO = "g"
READY_BANNER = "Ready!"
"""The last line of the NyBoard's boot banner, a few seconds after the port opens (the board resets on open)."""
OVERFLOW = "OVF"
"""Printed by the firmware when its input buffer overflows (467 bytes NyBoard, 2507 BiBoard)."""

NYBOARD = "NyBoard"
BIBOARD = "BiBoard"
_VERSION = re.compile(r"^(?P<board>[A-Z])[A-Z0-9]*_\d{6}$")
"""Firmware version line: a board letter (N NyBoard, B BiBoard), an optional revision, ``_`` and a YYMMDD date."""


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
GYRO_TOGGLE_NYBOARD = binary_command(GYRO_TOGGLE_TOKEN)
GYRO_OFF_BIBOARD = ascii_command(GYRO_BIBOARD_TOKEN, "b")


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


def board_of(version: str) -> str | None:
    """NYBOARD or BIBOARD from a firmware version line (``N_250224``, ``B10_241013``); None if not a version."""
    m = _VERSION.match(version.strip())
    if m is None:
        return None
    return {"N": NYBOARD, "B": BIBOARD}.get(m["board"])


def parse_query_reply(lines: Sequence[str]) -> tuple[str, str] | None:
    """(model, version) from the lines printed after ``?`` (its echo ``?`` and stray lines ignored); None if absent.

    The version is the first line that reads as one; the model is the line just before it.
    """
    text = [line for line in lines if line != QUERY_TOKEN]
    for i, line in enumerate(text):
        if board_of(line) is not None and i > 0:
            return text[i - 1], line
    return None
