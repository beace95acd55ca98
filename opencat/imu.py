"""The IMU as the firmware reads and prints it: the attitude convention, and the lines of ``gP`` and ``V``.

- **BiBoard** (src/imu.h ``print6Axis()``, with ``PRINT_ACCELERATION`` defined): ``gP`` prints continuously, ``gp``
  once (``C_PRINT``/``C_PRINT_OFF``, src/reaction.h ``case T_GYRO``), a line per IMU read while the gyro is on:
  ``ICM:%6.1f%6.1f%6.1f%7.1f%7.1f%7.1f\\t``, the real (gravity-free) accelerations x, y, z then yaw, pitch, roll in
  degrees; ``MCU:`` with the same layout on an MPU6050 board. The fields are fixed-width and may touch.
- **NyBoard** (src/imu.h ``print6Axis()``): ``v`` prints once, ``V`` toggles printing at every IMU read
  (``T_PRINT_GYRO``, ``T_VERBOSELY_PRINT_GYRO``, src/OpenCat.h): pitch and roll only, tab-separated, 5 decimals;
  built with ``READ_ACCELERATION``, then the real x, y and the world z accelerations, tab-separated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from opencat.boards import BIBOARD, NYBOARD
from opencat.protocol import ascii_command, binary_command
from opencat.versions import GYRO_SET_METHOD, FirmwareVersion, gyro_method

BIBOARD_PRINT_ON = "gP"
BIBOARD_PRINT_ONCE = "gp"
NYBOARD_PRINT_TOGGLE = "V"
NYBOARD_PRINT_ONCE = "v"
BIBOARD_PREFIXES = ("ICM:", "MCU:")
"""The chip a BiBoard line comes from: the ICM42670 or the MPU6050."""
BIBOARD_WIDTHS = (6, 6, 6, 7, 7, 7)
"""Characters of each field of a BiBoard line: three accelerations, then yaw, pitch, roll."""
NYBOARD_DECIMALS = 5
PRINTS_YAW = {BIBOARD: True, NYBOARD: False}
"""Whether a board's line has the yaw: the NyBoard's ``print6Axis()`` has it commented out."""
PRINT_RATE = (
    "one line per pass of the firmware's loop() in which the IMU was read (readEnvironment(), src/moduleManager.h "
    "on the BiBoard; print6Axis() after each IMU read on the NyBoard): while a gait plays, about a line per gait frame"
)
"""When a board prints its IMU lines; no fixed rate is in the source, so a record keeps each line's host time."""


@dataclass(frozen=True)
class ImuLine:
    """One printed IMU reading: degrees, and the accelerations when the line has them (None otherwise)."""

    pitch_deg: float
    roll_deg: float
    yaw_deg: float | None = None
    accel: tuple[float, float, float] | None = None  # x (forward), y, z as printed
    chip: str | None = None  # "ICM" or "MCU" on a BiBoard


def imu_deg(roll_rad: float, pitch_rad: float) -> tuple[float, float]:
    """(roll, pitch) deg as the firmware's IMU reports them, from the model's base roll and pitch (rad, x forward,
    y left, z up). The firmware's corrections level the body when roll > 0 is the left side up (the left legs'
    knees fold more) and pitch > 0 is the nose up (the front knees fold, the hind knees extend): roll as the model's,
    pitch negated."""
    return math.degrees(roll_rad), -math.degrees(pitch_rad)


def biboard_line(accel: tuple[float, float, float], ypr_deg: tuple[float, float, float], chip: str = "ICM") -> str:
    """The BiBoard's line for one reading, without its line end (``sprintf`` of ``print6Axis()``)."""
    if f"{chip}:" not in BIBOARD_PREFIXES:
        raise ValueError(f"chip must be ICM or MCU, got {chip!r}")
    text = "".join(f"{v:{w}.1f}" for v, w in zip((*accel, *ypr_deg), BIBOARD_WIDTHS, strict=True))
    return f"{chip}:{text}" + ("\t" if chip == "ICM" else "")


def parse_biboard_line(line: str) -> ImuLine | None:
    """The reading of a BiBoard ``ICM:``/``MCU:`` line (fields read by their widths); None for any other line."""
    text = line.rstrip("\r\n\t")
    prefix = next((p for p in BIBOARD_PREFIXES if text.startswith(p)), None)
    if prefix is None:
        return None
    body, values, at = text[len(prefix) :], [], 0
    for width in BIBOARD_WIDTHS:
        field = body[at : at + width]
        at += width
        try:
            values.append(float(field))
        except ValueError:
            return None
    if at != len(body):
        return None
    ax, ay, az, yaw, pitch, roll = values
    return ImuLine(pitch, roll, yaw, (ax, ay, az), prefix[:-1])


def nyboard_line(pitch_deg: float, roll_deg: float, accel: tuple[float, float, float] | None = None) -> str:
    """The NyBoard's line for one reading, without its line end: pitch, roll (and the accelerations), tab-separated."""
    text = f"{pitch_deg:.{NYBOARD_DECIMALS}f}\t{roll_deg:.{NYBOARD_DECIMALS}f}"
    return text if accel is None else text + "".join(f"\t{v:g}" for v in accel)


def parse_nyboard_line(line: str) -> ImuLine | None:
    """The reading of a NyBoard ``v``/``V`` line (2 or 5 tab-separated numbers); None for any other line."""
    fields = line.strip().split("\t")
    if len(fields) not in (2, 5):
        return None
    try:
        values = [float(v) for v in fields]
    except ValueError:
        return None
    if not all(math.isfinite(v) for v in values):
        return None
    accel = (values[2], values[3], values[4]) if len(values) == 5 else None
    return ImuLine(values[0], values[1], accel=accel)


def parse_imu_line(line: str, board: str) -> ImuLine | None:
    """The reading of a line as ``board`` (``biboard`` or ``nyboard``) prints it; None for any other line."""
    if board == BIBOARD:
        return parse_biboard_line(line)
    if board == NYBOARD:
        return parse_nyboard_line(line)
    raise ValueError(f"board must be {BIBOARD} or {NYBOARD}, got {board!r}")


@dataclass(frozen=True)
class ImuPrint:
    """How a firmware's continuous IMU print is turned on and off over serial."""

    on: bytes
    off: bytes
    toggles: bool  # the same command turns it on and off (the NyBoard's V): the host keeps the state
    echo: str  # the line the board prints once it has run the command


def imu_print(version: FirmwareVersion) -> ImuPrint | str:
    """The commands that turn the continuous IMU print on and off on this firmware, or why it has none (one line).

    BiBoard with the ``g`` sub-commands (from :data:`opencat.versions.BIBOARD_GB_SINCE`): ``gP`` on, ``gp`` (print
    once, ``C_PRINT_OFF``) off. An older BiBoard's ``g`` toggles the gyro's fineness whatever follows, so ``gP``
    there would change the gait's balance: none. NyBoard: ``V`` toggles printing at every IMU read.
    """
    if version.board == BIBOARD:
        if gyro_method(version) != GYRO_SET_METHOD:
            return (
                f"BiBoard firmware {version.text} predates the g sub-commands (gP): its g toggles the gyro's "
                "fineness, so the IMU print is not asked for"
            )
        return ImuPrint(
            ascii_command(BIBOARD_PRINT_ON[0], BIBOARD_PRINT_ON[1:]),
            ascii_command(BIBOARD_PRINT_ONCE[0], BIBOARD_PRINT_ONCE[1:]),
            toggles=False,
            echo=BIBOARD_PRINT_ON[0],
        )
    return ImuPrint(
        binary_command(NYBOARD_PRINT_TOGGLE), binary_command(NYBOARD_PRINT_TOGGLE), True, NYBOARD_PRINT_TOGGLE
    )


def imu_sample(
    board: str, roll_rad: float, pitch_rad: float, yaw_rad: float, accel: tuple[float, float, float] | None = None
) -> str:
    """The line ``board`` prints for a body at (roll, pitch, yaw) rad in the model's frame (x forward, z up):
    the attitude in the firmware's convention (:func:`imu_deg`; yaw as the model's), BiBoard with its accelerations
    (0 where ``accel`` is None), NyBoard pitch and roll only."""
    roll, pitch = imu_deg(roll_rad, pitch_rad)
    if board == BIBOARD:
        return biboard_line(accel or (0.0, 0.0, 0.0), (math.degrees(yaw_rad), pitch, roll))
    if board == NYBOARD:
        return nyboard_line(pitch, roll)
    raise ValueError(f"board must be {BIBOARD} or {NYBOARD}, got {board!r}")
