"""Petoi's skills as a controller (``controller=skill``): an OpenCat gait's frame table played at a set frame rate.

A gait (``period > 1`` in OpenCat's skill format ``{period, roll, pitch, angleRatio, frames...}``) is a cycle of
frames of 8 angles, joints 8-15 (shoulders LF, RF, RB, LB, then knees LF, RF, RB, LB), degrees x angleRatio.
Frame ``k`` is due at ``k / frame_rate_hz`` s; the controller returns it until the next one, and the robot's
actuator (with its firmware board, as the replay would stream it in ``L`` frames) turns it into servo targets.
A posture (``period == 1``: 16 angles) is held. The skills come from the shipped data file (Petoi's gaits, MIT,
``sweep/trial/skills/InstinctBittle_gaits.h``) or a user's ``Instinct*.h`` file or Skill Composer array
(``controller.instinct``). The seed shifts the first frame by a small noise (``controller.posture_noise_deg``), so
seeds differ in the posture the gait starts from.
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
from sweep.config.schema import RobotConfig
from sweep.config.typed import fail, positive
from sweep.trial.controllers.base import Sensed

SKILLS_FILE = Path(__file__).resolve().parent.parent / "skills" / "InstinctBittle_gaits.h"
"""Petoi's wkF, trF and crF, copied from OpenCat src/InstinctBittle.h (MIT licence, in the file's header)."""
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
    instinct: str | None = MISSING  # path of an Instinct*.h (or Skill Composer export); null = the shipped gaits
    frame_rate_hz: float = MISSING  # frames per second the gait is played at
    posture_noise_deg: float = MISSING  # deg, the first frame shifted by a uniform draw in +-this, per joint


@dataclass(frozen=True)
class Skill:
    """A checked skill: ``frames`` (n, 8) firmware degrees of joints 8-15 (angleRatio applied), and its source."""

    name: str
    frames: np.ndarray
    source: str
    shipped: bool = True  # from the shipped gaits (their bytes are the harness's); False: a user's file

    @property
    def period(self) -> int:
        return len(self.frames)

    def digest(self) -> str:
        """A digest of what a trial plays (the angles, in order): a user's file edited is another trial."""
        return hashlib.sha256(np.ascontiguousarray(self.frames, dtype=float).tobytes()).hexdigest()[:12]


@dataclass(frozen=True)
class SkillSpec:
    skill: Skill
    frame_rate_hz: float
    posture_noise_deg: float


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
    return Skill(name, frames, source)


def load_skill(name: str, instinct: str | None) -> Skill:
    """The skill ``name`` of the shipped gaits (``instinct`` null) or of the file ``instinct``."""
    path = SKILLS_FILE if instinct is None else Path(instinct).expanduser()
    key = "controller.instinct" if instinct is not None else "controller.skill"
    if not path.is_file():
        raise ConfigError(f"controller.instinct must name a readable Instinct*.h file, got {instinct!r}")
    skills = read_skills(path.read_text(errors="replace"))
    if name not in skills:
        known = ", ".join(skills) or "none"
        raise ConfigError(f"{key}: no skill {name!r} in {path.name} (skills: {known})")
    return dataclasses.replace(parse_skill(name, skills[name], path.name), shipped=instinct is None)


def check_skill(own: SkillConfig, groups: dict[str, Any], control_dt: float) -> SkillSpec:
    """The ``controller`` group of controller=skill, checked; the robot must have the firmware's joint map."""
    if groups["robot"].get("firmware") is None:
        raise ConfigError("controller=skill needs a robot with robot.firmware (an OpenCat robot, e.g. robot=bittle)")
    skill = load_skill(own.skill, own.instinct)
    physics_hz = 1.0 / groups["sim"]["dt"]
    if not (math.isfinite(own.frame_rate_hz) and 0 < own.frame_rate_hz <= physics_hz):
        fail("controller.frame_rate_hz", f"> 0 and at most the physics rate {physics_hz:g} Hz", own.frame_rate_hz)
    positive("controller.posture_noise_deg", own.posture_noise_deg, allow_zero=True)
    return SkillSpec(skill, own.frame_rate_hz, own.posture_noise_deg)


class SkillPlayer:
    """Plays a skill's frames in a loop at ``frame_rate_hz``, as the robot model's joint angles (rad)."""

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
        self._noise = np.zeros(8)
        self._frame = 0

    def reset(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self._noise = np.radians(rng.uniform(-1.0, 1.0, 8) * self.spec.posture_noise_deg)
        self._frame = 0

    def targets(self, sensed: Sensed) -> np.ndarray:
        k = math.floor(sensed.t_s * self.spec.frame_rate_hz + 1e-9)
        self._frame = k % len(self.frames)
        return self.frames[self._frame] + self._noise if k == 0 else self.frames[self._frame].copy()

    def state(self) -> dict[str, np.ndarray]:
        return {"skill_frame": np.array([self._frame], dtype=float)}
