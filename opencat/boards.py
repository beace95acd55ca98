"""The two OpenCat boards of a Bittle: their names, the serial line, the command buffers and the joint order.

A board is named ``nyboard`` or ``biboard`` everywhere (the config's ``robot.board.name``); :data:`DISPLAY_NAMES`
spells them for a user. ``immediate`` is no board: patched firmware that writes a frame at once (:mod:`opencat.motion`).
"""

from __future__ import annotations

NYBOARD = "nyboard"
BIBOARD = "biboard"
BOARD_NAMES = (BIBOARD, NYBOARD)
DISPLAY_NAMES = {NYBOARD: "NyBoard", BIBOARD: "BiBoard"}
VERSION_LETTERS = {"N": NYBOARD, "B": BIBOARD}
"""The first letter of a firmware version string (``N_250224``, ``B10_241013``) names its board."""

BAUD = 115200
"""bit/s of both boards' serial line (NyBoard V1 and BiBoard), 8N1; the old NyBoard V0's 57600 is not supported."""
BITS_PER_BYTE = 10
"""8N1: a start bit, 8 data bits, a stop bit."""
BYTE_S = BITS_PER_BYTE / BAUD
"""s on the wire per byte."""

BUFFER_BYTES = {NYBOARD: 467, BIBOARD: 2507}
"""``BUFF_LEN``, the command buffer a message must fit (src/OpenCat.h of each board)."""
UART_BYTES = {NYBOARD: 64, BIBOARD: 256}
"""The UART receive buffer: the AVR's 64 bytes, the ESP32's 256; bytes that arrive while it is full are lost."""
SERIAL_GAP_S = {NYBOARD: 0.005, BIBOARD: 0.010}
"""``SERIAL_TIMEOUT``: a gap between bytes this long closes a message without its terminator (src/OpenCat.h)."""
LONG_GAP_S = 0.2
"""``SERIAL_TIMEOUT_LONG``: the gap that closes a ``K`` (skill data) or ``b`` message (both boards' src/OpenCat.h)."""
READ_DELAY_S = 0.001
"""s: ``delay(1)`` after a command's token in ``read_serial()`` (NyBoard src/io.h, BiBoard src/moduleManager.h)."""

N_JOINTS = 16
"""``DOF``: joints of the firmware's joint array: 0 head pan, 1 head tilt, 2 tail, 3-7 unused on a Bittle,
8-11 shoulders (LF, RF, RB, LB), 12-15 knees."""
FIRST_JOINT = 8
"""A gait frame starts at joint 8 (``firstMotionJoint = DOF - WALKING_DOF``, src/skill.h)."""
GAIT_JOINTS = 8
"""``WALKING_DOF``: the joints of a gait frame, 8-15."""
SHOULDERS = (8, 9, 10, 11)
"""Shoulder (hip pitch) joints: 8 left front, 9 right front, 10 right back, 11 left back."""
KNEE_SHIFT = 4
"""A leg's knee is its shoulder's index + 4 (12 left front ... 15 left back)."""
JOINT_LIMITS_DEG = {8: (-200, 80), 9: (-200, 80), 10: (-80, 200), 11: (-80, 200)} | {
    k: (-80, 200) for k in (12, 13, 14, 15)
}
"""The firmware's own clamp of each leg joint, deg (``angleLimit``, src/OpenCat.h)."""
