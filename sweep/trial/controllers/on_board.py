"""A gait the board plays itself (``robot.delivery=skill``): the host puts the robot in ``balance`` and hands the
board a skill table; from then on the board's own loop (:mod:`opencat.gait`) writes the servos.

:func:`board_skill` makes the table of a checked controller, before any trial: Petoi's table of the chosen board
(controller=skill) or the CPG's limit cycle sampled at the board's pace (controller=cpg,
:mod:`sweep.trial.controllers.skill_table`). :class:`OnBoard` stands in the trial loop for the host's side: it holds
the ``balance`` posture while the robot settles (``kbalance``, with the firmware's random shift), then
:meth:`OnBoard.play` starts the board on the table (mirrored left for right when the firmware's ``k<name>`` would
mirror it: Petoi's gaits not named ...L, at random, :data:`opencat.skills.MIRROR_P`), and the loop sends
nothing more.
"""

from __future__ import annotations

import math

import numpy as np

from opencat.boards import GAIT_JOINTS
from opencat.gait import INTO_GAIT_SPEED
from opencat.motion import eased_targets
from opencat.postures import posture_shift
from opencat.skills import MIRROR_P, check_fits, mirror
from sweep.config.errors import ConfigError
from sweep.config.schema import RobotConfig
from sweep.trial.actuator import OnboardPlay
from sweep.trial.controllers.base import Sensed
from sweep.trial.controllers.open_loop_cpg import GAIT_SKIP_S, CpgSpec
from sweep.trial.controllers.petoi_skill import SkillSpec
from sweep.trial.controllers.skill_table import cpg_skill
from sweep.trial.delivery import BoardSkill, skill_pace
from sweep.trial.joint_map import FirmwareMap


def board_skill(name: str, spec, robot: RobotConfig) -> BoardSkill:
    """The table the board plays for a checked controller ``name`` with spec ``spec``; ConfigError if none fits."""
    pace = skill_pace(robot.board)
    if name == "skill" and isinstance(spec, SkillSpec):
        skill = spec.skill
        if skill.period < 2:
            raise ConfigError(
                f"controller.skill {skill.name!r} is a posture (period 1): robot.delivery=skill plays gaits"
            )
        out = BoardSkill(skill.name, np.rint(skill.frames).astype(int), pace, skill.expected_rp, by_name=skill.shipped)
        if not skill.shipped:  # a user's table goes up with K: it must fit the command buffer
            try:
                check_fits(out.array, pace.board)
            except ValueError as exc:
                raise ConfigError(f"controller.instinct: {exc}") from None
        return out
    if name == "cpg" and isinstance(spec, CpgSpec):
        return cpg_skill(spec, robot)
    raise ConfigError(f"robot.delivery=skill plays controller=skill or controller=cpg on the board, got {name!r}")


class OnBoard:
    """The host's side of a board-played skill: ``balance`` while settling, then the table is handed over."""

    plays_on_board = True

    def __init__(self, skill: BoardSkill, robot: RobotConfig) -> None:
        self.skill = skill
        self.fw = FirmwareMap.of(robot.firmware)
        self.balance_deg = float(robot.firmware.balance_deg)
        into = eased_targets(
            np.full(GAIT_JOINTS, self.balance_deg), skill.frames_deg[0], INTO_GAIT_SPEED[skill.pace.board]
        )
        move_s = len(into) * skill.pace.transform_pass_s
        self.transient_s = max(GAIT_SKIP_S, move_s + skill.cycle_s)  # the move into the gait and its first cycle
        self._hold = self.fw.gait_model_rad(np.full(GAIT_JOINTS, self.balance_deg))
        self.mirrored = False

    def reset(self, seed: int) -> None:
        """``kbalance``: the posture with the board's random shift on every joint (int8, truncated); then, for a
        table played with ``k<name>`` whose name does not end in L, the firmware's random mirror (MIRROR_P)."""
        rng = np.random.default_rng(seed)
        shift = posture_shift(self.skill.pace.board, rng)
        self._hold = self.fw.gait_model_rad(np.full(GAIT_JOINTS, float(math.trunc(self.balance_deg + shift))))
        may_mirror = self.skill.by_name and not self.skill.name.endswith("L")
        self.mirrored = bool(may_mirror and rng.random() < MIRROR_P[self.skill.pace.board])

    def targets(self, sensed: Sensed) -> np.ndarray:
        return self._hold.copy()

    def state(self) -> dict[str, np.ndarray]:
        return {}

    def play(self) -> OnboardPlay:
        """The skill as the board plays it (``k<name>`` or ``K``), for :meth:`sweep.trial.world.World.play`."""
        sk = self.skill
        frames, expected = mirror(sk.frames_deg, sk.expected_rp) if self.mirrored else (sk.frames_deg, sk.expected_rp)
        return OnboardPlay(frames, sk.pace, expected, self.fw.gait_model_rad, self.fw.gait_degrees)
