"""Petoi's skills as a controller (``controller=skill``): an OpenCat gait's frame table, the chosen board's own.

A gait (``period > 1`` in OpenCat's skill format ``{period, roll, pitch, angleRatio, frames...}``) is a cycle of
frames of 8 angles, joints 8-15 (shoulders LF, RF, RB, LB, then knees LF, RF, RB, LB), degrees x angleRatio.
The two boards ship different tables for the same gait, each for its own pace (NyBoard trF 21 frames, BiBoard 48):
the table is the one of ``robot.board.name`` (``sweep/trial/skills/InstinctBittle_gaits.h`` from OpenCat,
``InstinctBittleESP_gaits.h`` from OpenCatEsp32, both MIT), or a user's ``Instinct*.h`` file or Skill Composer
array (``controller.instinct``).

By default the board plays the table itself (``robot.delivery`` null or ``skill``: :mod:`sweep.trial.onboard`,
as ``k<name>`` does on the robot). With ``robot.delivery=stream`` :class:`SkillPlayer` streams its frames instead,
frame ``k`` due at ``k`` times the board's frame time, through the board's ``L`` easing: what a host streaming
Petoi's table would get.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import MISSING

from cpg import LEGS
from sweep.config.errors import ConfigError
from sweep.config.schema import BoardConfig, RobotConfig
from sweep.config.typed import typed
from sweep.trial.controllers.base import Controller, Sensed
from sweep.trial.delivery import skill_pace

SKILLS_DIR = Path(__file__).resolve().parent.parent / "skills"
SKILLS_FILES = {"nyboard": SKILLS_DIR / "InstinctBittle_gaits.h", "biboard": SKILLS_DIR / "InstinctBittleESP_gaits.h"}
"""Petoi's wkF, trF, crF, bk, trL and wkL per board: OpenCat src/InstinctBittle.h (NyBoard) and OpenCatEsp32
src/InstinctBittleESP.h (BiBoard), copied unchanged (MIT licence, in each file's header)."""
ALIASES = {"biboard": {"bk": "bkF"}}
"""Names a board plays as another skill: the BiBoard runs ``kbk`` as bkF (OpenCatEsp32 src/reaction.h)."""
FIRST_JOINT = 8
"""A gait frame starts at firmware joint 8 (OpenCat: ``firstMotionJoint = DOF - WALKING_DOF``)."""
GAIT_JOINTS = 8
POSTURE_JOINTS = 16
HEADER = 4
"""{period, expected roll, expected pitch, angleRatio} before the frames of a gait or posture (OpenCat skill.h)."""
INT8 = (-128, 127)
"""A skill's angles are int8 in the firmware (``const int8_t``, OpenCat src/InstinctBittle.h); x angleRatio after.
The firmware's ``angleLimit`` table (src/OpenCat.h) is not a bound on skill angles: Petoi's crF puts the LF
shoulder at 89 deg, past that table's 80."""
SERVO_REACH_DEG = 135.0
"""deg either side of a servo's zero: the Bittle's P1S and P1L servos travel about 270-290 deg (datasheet, 500-2500 us
pulses), so an angle past +-135 (x angleRatio: int8 x 2 reaches +-254) is one the robot cannot take. Petoi's gaits
stay within -50..110."""
_ARRAY = re.compile(r"(?:const\s+)?int8_t\s+(\w+)\s*\[\s*\]\s*(?:PROGMEM\s*)?=\s*\{([^}]*)\}", re.S)
_COMMENTS = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
_INTEGER = re.compile(r"[+-]?\d+")


@dataclass
class SkillConfig:
    """``controller=skill``: which skill, from where, how fast (values in conf/controller/skill.yaml)."""

    name: str = MISSING
    skill: str = MISSING  # a skill's name in the file
    instinct: str | None = MISSING  # path of an Instinct*.h (or Skill Composer export); null = the board's gaits


@dataclass(frozen=True)
class Skill:
    """A checked skill: ``frames`` (n, 8) firmware degrees of joints 8-15 (angleRatio applied), and its source."""

    name: str
    frames: np.ndarray
    source: str
    shipped: bool = True  # from the shipped gaits (their bytes are the harness's); False: a user's file
    expected_rp: tuple[int, int] = (0, 0)  # the header's expected (roll, pitch), deg: the posture balance keeps

    @property
    def period(self) -> int:
        return len(self.frames)

    def digest(self) -> str:
        """A digest of what a trial plays (the angles, in order): a user's file edited is another trial."""
        return hashlib.sha256(np.ascontiguousarray(self.frames, dtype=float).tobytes()).hexdigest()[:12]


@dataclass(frozen=True)
class SkillSpec:
    skill: Skill
    frame_rate_hz: float  # frames per second a stream of the table runs at: the board's own frame pace


def read_skills(text: str) -> dict[str, list[int]]:
    """Every ``int8_t name[] = {...}`` array of a C source (an Instinct*.h, a Skill Composer export), by name."""
    out: dict[str, list[int]] = {}
    for name, body in _ARRAY.findall(_COMMENTS.sub("", text)):
        if name in out:  # the C compiler refuses a second definition; silently taking the last would hide it
            raise ConfigError(f"skill {name!r} is defined twice in the file: keep one")
        values = [v.strip() for v in body.split(",") if v.strip()]
        for i, v in enumerate(values):
            if not _INTEGER.fullmatch(v):
                raise ConfigError(f"skill {name!r}: value {i} must be an integer, got {v!r}")
        out[name] = [int(v) for v in values]
    return out


def parse_skill(name: str, data: list[int], source: str) -> Skill:
    """A gait or posture from its flat OpenCat array; ConfigError naming the frame and joint of a bad angle."""
    key = f"skill {name!r} ({source})"
    if len(data) < HEADER:
        raise ConfigError(f"{key} must start with {{period, roll, pitch, angleRatio}}, got {len(data)} values")
    period, ratio = data[0], data[3]
    if period < 1:
        raise ConfigError(
            f"{key} has period {period}: controller=skill plays gaits (period > 1) and postures (period 1)"
            + (", not behaviours (period < 0)" if period < 0 else "")
        )
    if ratio not in (1, 2):
        raise ConfigError(f"{key}: angleRatio must be 1 or 2, got {ratio}")
    width = GAIT_JOINTS if period > 1 else POSTURE_JOINTS
    expected = HEADER + period * width
    if len(data) != expected:
        raise ConfigError(f"{key} must hold {expected} values (4 + period {period} x {width} angles), got {len(data)}")
    raw = np.array(data[HEADER:], dtype=float).reshape(period, width)
    for k, j in zip(*np.nonzero((raw < INT8[0]) | (raw > INT8[1])), strict=True):
        joint = j + (FIRST_JOINT if width == GAIT_JOINTS else 0)
        raise ConfigError(
            f"{key}: frame {k}, joint {joint} is {raw[k, j]:g}, outside the firmware's int8 angles "
            f"{INT8[0]}..{INT8[1]} (x angleRatio {ratio})"
        )
    frames = raw * ratio
    for k, j in zip(*np.nonzero(np.abs(frames) > SERVO_REACH_DEG), strict=True):
        joint = j + (FIRST_JOINT if width == GAIT_JOINTS else 0)
        raise ConfigError(
            f"{key}: frame {k}, joint {joint} is {frames[k, j]:g} deg (x angleRatio {ratio}), past the servos' "
            f"reach of +-{SERVO_REACH_DEG:g} deg from their zero"
        )
    if width == POSTURE_JOINTS:
        frames = frames[:, FIRST_JOINT:]
    return Skill(name, frames, source, expected_rp=(int(data[1]), int(data[2])))


def load_skill(name: str, instinct: str | None, board: str = "biboard") -> Skill:
    """The skill ``name`` of ``board``'s shipped gaits (``instinct`` null) or of the file ``instinct``."""
    if instinct is None and board not in SKILLS_FILES:
        raise ConfigError(
            f"robot.board.name must be one of {', '.join(SKILLS_FILES)} for controller=skill's shipped tables (each "
            f"board has its own), got {board!r}: or give a table with controller.instinct"
        )
    path = SKILLS_FILES[board] if instinct is None else Path(instinct).expanduser()
    key = "controller.instinct" if instinct is not None else "controller.skill"
    if not path.is_file():
        raise ConfigError(f"controller.instinct must name a readable Instinct*.h file, got {instinct!r}")
    skills = read_skills(path.read_text(errors="replace"))
    played = ALIASES.get(board, {}).get(name, name) if instinct is None else name
    if played not in skills:
        known = ", ".join(skills) or "none"
        where = f"{path.name}, the {board}'s gaits" if instinct is None else path.name
        raise ConfigError(f"{key}: no skill {name!r} in {where} (skills: {known})")
    return dataclasses.replace(parse_skill(played, skills[played], path.name), shipped=instinct is None)


def check_skill(own: SkillConfig, groups: dict[str, Any], control_dt: float) -> SkillSpec:
    """The ``controller`` group of controller=skill, checked; the robot must have the firmware's joint map."""
    robot = groups["robot"]
    if robot.get("firmware") is None or robot.get("board") is None:
        raise ConfigError(
            "controller=skill needs a robot with an OpenCat board (robot.firmware and robot.board, e.g. robot=bittle)"
        )
    board = typed(robot["board"], BoardConfig, "robot.board")
    skill = load_skill(own.skill, own.instinct, board.name)
    if board.name not in SKILLS_FILES:  # a user's table on patched firmware: streamed at the BiBoard's pace
        board = dataclasses.replace(board, name="biboard")
    return SkillSpec(skill, 1.0 / skill_pace(board).frame_s)


class SkillPlayer(Controller):
    """Streams a skill's frames in a loop at ``frame_rate_hz``, as the robot model's joint angles (rad)."""

    def __init__(self, spec: SkillSpec, robot: RobotConfig) -> None:
        fw = robot.firmware
        if fw is None:  # checked by check_skill; a builder may be called with another robot
            raise ConfigError("controller=skill needs a robot with robot.firmware")
        self.spec = spec
        cols = [fw.legs[leg].hip_index - FIRST_JOINT for leg in LEGS] + [
            fw.legs[leg].knee_index - FIRST_JOINT for leg in LEGS
        ]
        deg = spec.skill.frames[:, cols]  # (n, 8) hips LF, RF, LH, RH, then knees, firmware degrees
        sign = np.repeat([fw.hip_sign, fw.knee_sign], 4)
        offset = np.repeat([fw.hip_offset_deg, fw.knee_offset_deg], 4)
        self.frames = np.radians((deg - offset) / sign)  # model angles: firmware deg = sign * deg(model) + offset
        self.transient_s = spec.skill.period / spec.frame_rate_hz  # one cycle from the start
        self._frame = 0

    def reset(self, seed: int) -> None:
        self._frame = 0

    def targets(self, sensed: Sensed) -> np.ndarray:
        k = math.floor(sensed.t_s * self.spec.frame_rate_hz + 1e-9)
        self._frame = k % len(self.frames)
        return self.frames[self._frame].copy()

    def state(self) -> dict[str, np.ndarray]:
        return {"skill_frame": np.array([self._frame], dtype=float)}
