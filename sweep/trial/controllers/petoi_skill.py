"""Petoi's skills as a controller (``controller=skill``): an OpenCat gait's frame table, the chosen board's own.

A gait (``period > 1`` in OpenCat's skill format ``{period, roll, pitch, angleRatio, frames...}``) is a cycle of
frames of 8 angles, joints 8-15 (shoulders LF, RF, RB, LB, then knees LF, RF, RB, LB), degrees x angleRatio.
The two boards ship different tables for the same gait, each for its own pace:
the table is the one of ``robot.board.name`` (``sweep/trial/skills/InstinctBittle_gaits.h`` from OpenCat,
``InstinctBittleESP_gaits.h`` from OpenCatEsp32, both MIT), or a user's ``Instinct*.h`` file or Skill Composer
array (``controller.instinct``).

By default the board plays the table itself (``robot.delivery`` null or ``skill``: :mod:`opencat.gait`,
as ``k<name>`` does on the robot). With ``robot.delivery=stream`` :class:`SkillPlayer` streams its frames instead,
frame ``k`` due at ``k`` times the board's frame time, through the board's ``L`` easing: what a host streaming
Petoi's table would get.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import MISSING

from cpg import LEGS
from opencat.boards import BIBOARD, FIRST_JOINT, NYBOARD
from opencat.skills import SkillFormatError, read_arrays, read_table
from sweep.config.errors import ConfigError
from sweep.config.schema import BoardConfig, RobotConfig
from sweep.config.typed import typed
from sweep.trial.controllers.base import Controller, Sensed
from sweep.trial.delivery import skill_pace

SKILLS_DIR = Path(__file__).resolve().parent.parent / "skills"
SKILLS_FILES = {NYBOARD: SKILLS_DIR / "InstinctBittle_gaits.h", BIBOARD: SKILLS_DIR / "InstinctBittleESP_gaits.h"}
"""Petoi's wkF, trF, crF, bk, trL and wkL per board: OpenCat src/InstinctBittle.h (NyBoard) and OpenCatEsp32
src/InstinctBittleESP.h (BiBoard), copied unchanged (MIT licence, in each file's header)."""
ALIASES = {BIBOARD: {"bk": "bkF"}}
"""Names a board plays as another skill: the BiBoard runs ``kbk`` as bkF (OpenCatEsp32 src/reaction.h)."""
SERVO_REACH_DEG = 135.0
"""deg either side of a servo's zero: the Bittle's P1S and P1L servos travel about 270-290 deg (datasheet, 500-2500 us
pulses), so an angle past +-135 (x angleRatio: int8 x 2 reaches +-254) is one the robot cannot take. Petoi's gaits
stay within -50..110."""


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
    try:
        return read_arrays(text)
    except SkillFormatError as exc:
        raise ConfigError(str(exc)) from None


def parse_skill(name: str, data: list[int], source: str) -> Skill:
    """A gait or posture from its flat OpenCat array; ConfigError naming the frame and joint of a bad angle."""
    try:
        table = read_table(data, f"skill {name!r} ({source})")
    except SkillFormatError as exc:
        raise ConfigError(str(exc)) from None
    frames = table.frames
    for k, j in zip(*np.nonzero(np.abs(frames) > SERVO_REACH_DEG), strict=True):
        raise ConfigError(
            f"skill {name!r} ({source}): frame {k}, joint {j + table.first_joint} is {frames[k, j]:g} deg "
            f"(x angleRatio {table.angle_ratio}), past the servos' reach of +-{SERVO_REACH_DEG:g} deg from their zero"
        )
    if table.first_joint == 0:  # a posture: its leg joints
        frames = frames[:, FIRST_JOINT:]
    return Skill(name, frames, source, expected_rp=table.expected_rp)


def load_skill(name: str, instinct: str | None, board: str = BIBOARD) -> Skill:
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
        board = dataclasses.replace(board, name=BIBOARD)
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
