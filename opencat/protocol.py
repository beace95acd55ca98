"""The OpenCat serial protocol: command tokens, the ``L`` joint frame, echoes and the lines a board prints.

- The first byte of a message is its token (``read_serial()``: NyBoard src/io.h, BiBoard src/moduleManager.h).
  Lower-case (and symbol) tokens take ASCII arguments and end with ``\\n``; the NyBoard strips ``\\n`` but not
  ``\\r``, so ``\\r`` must never be sent. Upper-case tokens take binary int8 arguments (two's complement) and end
  with ``~``; without a terminator a message closes after a gap (:data:`opencat.boards.SERIAL_GAP_S`).
- After each command the firmware prints its token and ``\\r\\n``, the echo (``reaction()``, src/reaction.h).
  ``?`` prints the model and the firmware version before its echo.
- ``L`` + 16 int8 angles (joints 0-15, whole degrees) + ``~``: a blocking eased move (:mod:`opencat.motion`),
  echoed ``L`` when it is done.
- Gyro balance: ``G`` toggles it and echoes ``G`` (on) or ``g`` (off) on the firmware that has it; later BiBoards
  take ``gb``/``gB`` (:mod:`opencat.versions`). The command after ``d`` (rest) turns balance back on and prints ``G``.
No I/O here: the host's link (``bittle.link``) owns the port.
"""

from __future__ import annotations

from collections.abc import Sequence

from opencat.boards import N_JOINTS

TERMINATOR = b"~"
"""Ends a binary message (byte 126)."""
LINE_END = b"\n"
MAX_BINARY_ANGLE = 125
"""deg; the largest |angle| in a binary message: 126 is the terminator ``~`` and would cut it short."""
FRAME_BYTES = 1 + N_JOINTS + 1
"""Bytes of an ``L`` frame: token, 16 int8 angles, ``~``."""
ECHO_BYTES = 3
"""The echo of a one-letter command: the token, ``\\r\\n``."""

FRAME_TOKEN = "L"
QUERY_TOKEN = "?"
SKILL_TOKEN = "k"
SKILL_DATA_TOKEN = "K"
REST_TOKEN = "d"
GYRO_TOGGLE_TOKEN = "G"
GYRO_BIBOARD_TOKEN = "g"
GYRO_ON_ECHO = "G"
GYRO_OFF_ECHO = "g"
READY_BANNER = "Ready!"
"""The last line of the boot banner (``initRobot()``, src/OpenCat.h); a NyBoard resets when its port opens."""
BOOT_LINES = ("k", "* Start *")
"""The first lines of the boot banner, before model, version and :data:`READY_BANNER`."""
OVERFLOW = "OVF"
"""Printed when a command overflows the command buffer (NyBoard ``OVF``, BiBoard ``Cmd Length: <n>OVF<token>``)."""
SKILL_DATA_ECHO = {"nyboard": "k", "biboard": "K"}
"""The echo of ``K``: the NyBoard turns the token into ``T_SKILL`` before echoing, the BiBoard echoes the token it
read (``reaction()``, src/reaction.h)."""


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


def int8_values(data: bytes) -> list[int]:
    """Bytes of a binary message's arguments as int8 values (two's complement)."""
    return [b - 256 if b > 127 else b for b in data]


def joint_frame(angles: Sequence[int]) -> bytes:
    """The ``L`` frame setting joints 0-15 to ``angles`` (whole degrees, |angle| <= 125): 18 bytes."""
    if len(angles) != N_JOINTS:
        raise ValueError(f"an L frame holds {N_JOINTS} joint angles (joints 0-15), got {len(angles)}")
    return binary_command(FRAME_TOKEN, angles)


def frame_angles(frame: bytes) -> tuple[int, ...]:
    """The 16 angles (deg) of an ``L`` frame made by :func:`joint_frame`; ValueError if it is not one."""
    if len(frame) != FRAME_BYTES or frame[:1] != FRAME_TOKEN.encode() or frame[-1:] != TERMINATOR:
        raise ValueError(f"an L frame is {FRAME_BYTES} bytes 'L' + 16 int8 + '~', got {frame!r}")
    return tuple(int8_values(frame[1:-1]))


QUERY = ascii_command(QUERY_TOKEN)
BALANCE = ascii_command(SKILL_TOKEN, "balance")
REST = ascii_command(REST_TOKEN)
GYRO_TOGGLE = binary_command(GYRO_TOGGLE_TOKEN)
GYRO_ON_QUERY_BIBOARD = ascii_command(GYRO_BIBOARD_TOKEN, "B?")
"""``gB?``: balance on, then print the state."""
GYRO_OFF_QUERY_BIBOARD = ascii_command(GYRO_BIBOARD_TOKEN, "b?")
"""``gb?``: balance off, then print the state (:data:`opencat.versions.BIBOARD_GB_QUERY_SINCE`)."""


def echo_token(command: bytes) -> str:
    """The line the firmware prints once it has run ``command``: its token."""
    return command[:1].decode("ascii")


def print_lines(lines: Sequence[str]) -> bytes:
    """Lines as the firmware prints them (``PTL``): each ended by ``\\r\\n``."""
    return b"".join(text.encode("latin-1", "replace") + b"\r\n" for text in lines)


class LineBuffer:
    """Bytes from the board split into lines (``\\r\\n`` or ``\\n``), ``\\r`` and blanks dropped."""

    def __init__(self) -> None:
        self._pending = b""

    def feed(self, data: bytes) -> list[str]:
        """Complete lines in ``data`` (with what was left over before); a partial line waits for more."""
        *lines, self._pending = (self._pending + data).split(b"\n")
        return [t for t in (line.rstrip(b"\r").decode("ascii", "replace").strip() for line in lines) if t]
