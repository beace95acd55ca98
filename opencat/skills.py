"""The skill table format: OpenCat's ``Instinct*.h`` arrays and the ``K`` payload (src/skill.h, src/reaction.h).

A skill is a flat int8 array ``{period, expected roll, expected pitch, angleRatio, frames...}``: a gait (period > 1)
has frames of 8 angles, joints 8-15 (shoulders LF, RF, RB, LB, then knees LF, RF, RB, LB); a posture (period 1)
one frame of all 16 joints; angles are degrees / angleRatio. ``Instinct*.h`` holds them as
``const int8_t name[] PROGMEM = {...};``; ``K`` sends one as binary arguments, played at once as ``tmp``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from opencat.boards import BAUD, BIBOARD, BITS_PER_BYTE, BUFFER_BYTES, FIRST_JOINT, GAIT_JOINTS, N_JOINTS, NYBOARD
from opencat.protocol import MAX_BINARY_ANGLE

HEADER = 4
"""{period, expected roll, expected pitch, angleRatio} before a skill's frames (src/skill.h)."""
INT8 = (-128, 127)
"""A skill's angles are int8 in the firmware (``const int8_t``, src/InstinctBittle.h); x angleRatio after."""
ANGLE_RATIOS = (1, 2)
MAX_GAIT_FRAMES = 125
"""Frames of a gait at most: the period is an int8 (``period = (int8_t)newCmd[0]``, src/skill.h: 128 and more read
as a behaviour), and a period of 126 would be the byte of the terminator ``~``; 125 keeps clear of both."""
NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,8}")
"""A skill's name that ``k<name>`` can call on a NyBoard: a C identifier of at most 9 characters, as its commands
hold 10 with the token (``CMD_LEN``, src/OpenCat.h)."""
_ARRAY = re.compile(r"(?:const\s+)?int8_t\s+(\w+)\s*\[\s*\]\s*(?:PROGMEM\s*)?=\s*\{([^}]*)\}", re.S)
_COMMENTS = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
_INTEGER = re.compile(r"[+-]?\d+")


class SkillFormatError(ValueError):
    """A skill array or a C source that is not in the firmware's format; the message names the skill."""


@dataclass(frozen=True)
class SkillTable:
    """A skill as the firmware stores it, read: ``frames`` (period, 8 or 16) deg with angleRatio applied."""

    period: int
    expected_rp: tuple[int, int]
    angle_ratio: int
    frames: np.ndarray

    @property
    def first_joint(self) -> int:
        """The firmware joint of the frames' first column: 8 for a gait, 0 for a posture."""
        return FIRST_JOINT if self.period > 1 else 0


def read_arrays(text: str) -> dict[str, list[int]]:
    """Every ``int8_t name[] = {...}`` array of a C source (an Instinct*.h, a Skill Composer export), by name."""
    out: dict[str, list[int]] = {}
    for name, body in _ARRAY.findall(_COMMENTS.sub("", text)):
        if name in out:  # the C compiler refuses a second definition; silently taking the last would hide it
            raise SkillFormatError(f"skill {name!r} is defined twice in the file: keep one")
        values = [v.strip() for v in body.split(",") if v.strip()]
        for i, v in enumerate(values):
            if not _INTEGER.fullmatch(v):
                raise SkillFormatError(f"skill {name!r}: value {i} must be an integer, got {v!r}")
        out[name] = [int(v) for v in values]
    return out


def read_table(data: list[int], label: str) -> SkillTable:
    """A gait or posture from its flat array; SkillFormatError starting with ``label`` (the skill and its file)."""
    if len(data) < HEADER:
        raise SkillFormatError(f"{label} must start with {{period, roll, pitch, angleRatio}}, got {len(data)} values")
    period, ratio = data[0], data[3]
    if period < 1:
        raise SkillFormatError(
            f"{label} has period {period}: controller=skill plays gaits (period > 1) and postures (period 1)"
            + (", not behaviours (period < 0)" if period < 0 else "")
        )
    if ratio not in ANGLE_RATIOS:
        raise SkillFormatError(f"{label}: angleRatio must be 1 or 2, got {ratio}")
    width = GAIT_JOINTS if period > 1 else N_JOINTS
    expected = HEADER + period * width
    if len(data) != expected:
        raise SkillFormatError(
            f"{label} must hold {expected} values (4 + period {period} x {width} angles), got {len(data)}"
        )
    raw = np.array(data[HEADER:], dtype=float).reshape(period, width)
    first = FIRST_JOINT if width == GAIT_JOINTS else 0
    for k, j in zip(*np.nonzero((raw < INT8[0]) | (raw > INT8[1])), strict=True):
        raise SkillFormatError(
            f"{label}: frame {k}, joint {j + first} is {raw[k, j]:g}, outside the firmware's int8 angles "
            f"{INT8[0]}..{INT8[1]} (x angleRatio {ratio})"
        )
    return SkillTable(period, (int(data[1]), int(data[2])), ratio, raw * ratio)


MIRROR_COLUMNS = (1, 0, 3, 2, 5, 4, 7, 6)
"""``Skill::mirror()`` on a gait frame: LF <-> RF and RB <-> LB, shoulders and knees (both boards' src/skill.h)."""
MIRROR_P = {NYBOARD: 0.5, BIBOARD: 0.08}
"""Chance that ``k<name>`` of a gait not named ...L plays it mirrored: NyBoard ``random(100) % 2`` (src/skill.h
``loadFrame``); BiBoard ``(random(10) > 7 && random(10) > 5) || coinFace``, with ``coinFace`` true at boot and
flipped by every load (src/skill.h ``loadBySkillName``), so false for the first gait after boot and ``kbalance``:
2/10 x 4/10. Names ending in R always mirror (their L table); ``K`` uploads never do."""


def mirror(frames_deg: np.ndarray, expected_rp: tuple[float, float]) -> tuple[np.ndarray, tuple[float, float]]:
    """A gait mirrored left for right, as ``Skill::mirror()`` does: columns swapped, the expected roll negated."""
    return np.asarray(frames_deg)[:, list(MIRROR_COLUMNS)], (-expected_rp[0], expected_rp[1])


def skill_array(frames_deg: np.ndarray, expected_rp: tuple[int, int] = (0, 0)) -> tuple[list[int], int]:
    """The firmware's flat int8 array of a gait ``{period, roll, pitch, angleRatio, frames...}`` and its angleRatio.

    ``frames_deg`` (n, 8) whole degrees of joints 8-15. angleRatio 2 (angles halved) when an angle is past +-125:
    126 would read as the terminator ``~`` (OpenCat src/io.h) and int8 stops at 127.
    """
    frames = np.rint(np.asarray(frames_deg, dtype=float)).astype(int)
    if frames.ndim != 2 or frames.shape[1] != GAIT_JOINTS or len(frames) < 2:
        raise ValueError(f"a gait skill needs (frames >= 2, 8) angles, got shape {frames.shape}")
    ratio = 2 if np.abs(frames).max() > MAX_BINARY_ANGLE else 1
    if ratio == 2:
        frames = np.trunc(frames / 2).astype(int)
        if np.abs(frames).max() > MAX_BINARY_ANGLE:
            raise ValueError("a gait angle past +-250 deg cannot be written in the skill format")
    return [len(frames), int(expected_rp[0]), int(expected_rp[1]), ratio, *frames.ravel().tolist()], ratio


def message_bytes(array: list[int]) -> int:
    """Bytes of the ``K`` message's body the board buffers: the array and the terminator ``~``."""
    return len(array) + 1


def max_frames(board: str) -> int:
    """The most gait frames a ``K`` table may hold on ``board``: its command buffer, and the int8 period."""
    return min((BUFFER_BYTES[board] - 1 - HEADER) // GAIT_JOINTS, MAX_GAIT_FRAMES)


def check_fits(array: list[int], board: str) -> None:
    """ValueError naming the board's buffer and the table's size when a ``K`` array does not fit."""
    if array[0] > MAX_GAIT_FRAMES:
        raise ValueError(
            f"a skill of {array[0]} frames is over the firmware's {MAX_GAIT_FRAMES} (its period is an int8, and 126 "
            "would read as the terminator ~)"
        )
    need, limit = message_bytes(array), BUFFER_BYTES[board]
    if need > limit:
        frames = (limit - 1 - HEADER) // GAIT_JOINTS
        raise ValueError(
            f"a skill of {array[0]} frames takes {need} bytes with its terminator, over the {board}'s command buffer "
            f"of {limit} bytes (BUFF_LEN; at most {frames} gait frames)"
        )


def upload_s(array: list[int], baud: int = BAUD) -> float:
    """s on the wire for a ``K`` message (token, array, ``~``) at ``baud``, 8N1."""
    return (1 + message_bytes(array)) * BITS_PER_BYTE / baud


def c_source(name: str, array: list[int], comment: list[str]) -> str:
    """A skill array as ``Instinct*.h`` writes it: the ``comment`` lines, then
    ``const int8_t <name>[] PROGMEM = {period, roll, pitch, ratio, frames};``, a gait's 8 angles a line."""
    head = ", ".join(str(v) for v in array[:HEADER])
    rows = [
        ", ".join(f"{v:4d}" for v in array[HEADER + GAIT_JOINTS * k : HEADER + GAIT_JOINTS * (k + 1)])
        for k in range(array[0])
    ]
    body = ",\n".join(f"  {r}" for r in rows)
    lines = [f"// {line}" for line in comment]
    return "\n".join([*lines, f"const int8_t {name}[] PROGMEM = {{", f"{head},", body, "};", ""])
