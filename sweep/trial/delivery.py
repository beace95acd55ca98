"""How a gait reaches an OpenCat board (``robot.delivery``): streamed frame by frame, or as a skill the board plays.

- ``stream``: the host sends an ``L`` frame per control step; the board eases to each one
  (:mod:`opencat.motion`, :class:`sweep.trial.actuator.BoardPlant`). The CPG controllers' way.
- ``skill``: the gait goes to the board once, as a skill table, and the board plays it at its own pace with no
  further traffic (:mod:`opencat.gait`): Petoi's gaits (``k<name>``, controller=skill) and the CPG's
  limit cycle sampled into a table (uploaded with ``K``). ``null`` (the default): each controller's own way.

:class:`BoardSkill` is the table a board plays (:func:`sweep.trial.controllers.skill_table.cpg_skill` samples a
CPG into one; :mod:`sweep.trial.controllers.petoi_skill` reads Petoi's).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from opencat.boards import BOARD_NAMES
from opencat.gait import BIBOARD_LOOP_MS, NYBOARD_PASS_MS, SkillPace
from opencat.skills import skill_array
from sweep.config.errors import ConfigError
from sweep.config.schema import BoardConfig, RobotConfig

STREAM, SKILL = "stream", "skill"
DELIVERIES = (STREAM, SKILL)
SKILL_BOARDS = BOARD_NAMES
"""Boards whose skill playback is modelled (``immediate`` stands for patched firmware: it has no skill loop)."""


@dataclass(frozen=True)
class BoardSkill:
    """A gait table a board plays: ``frames_deg`` (n, 8) whole firmware degrees of joints 8-15, angleRatio applied."""

    name: str
    frames_deg: np.ndarray
    pace: SkillPace
    expected_rp: tuple[int, int] = (0, 0)  # the skill's expected (roll, pitch), deg: the balance levels to it
    cycles: int = 1  # CPG cycles the table holds (Petoi's: 1)
    source_period_s: float | None = None  # the CPG's own period, s (None for Petoi's)
    clamped: int = 0  # angles clamped to robot.firmware's safe limits when sampled
    worst_clamp_deg: int = 0  # the largest of those clamps, deg
    by_name: bool = False  # played with k<name> (Petoi's shipped tables): the firmware may mirror it on load

    @property
    def period(self) -> int:
        return len(self.frames_deg)

    @property
    def array(self) -> list[int]:
        """The firmware's skill array ``{period, roll, pitch, angleRatio, frames...}`` (what ``K`` sends)."""
        return skill_array(self.frames_deg, self.expected_rp)[0]

    @property
    def cycle_s(self) -> float:
        """s the board takes for the whole table on level ground (:attr:`SkillPace.cycle_s`)."""
        return self.pace.cycle_s(self.period)

    @property
    def gait_cycle_s(self) -> float:
        """s per gait cycle as played: the table's time over the cycles it holds."""
        return self.cycle_s / self.cycles

    def digest(self) -> str:
        return hashlib.sha256(np.ascontiguousarray(self.frames_deg, dtype=float).tobytes()).hexdigest()[:12]


def skill_pace(board: BoardConfig) -> SkillPace:
    """The skill pace of ``robot.board`` (its loop and pass times, runDelay, balance), defaults where null."""
    return SkillPace(
        board=board.name,
        loop_ms=BIBOARD_LOOP_MS if board.loop_ms is None else float(board.loop_ms),
        pass_ms=NYBOARD_PASS_MS if board.skill_pass_ms is None else float(board.skill_pass_ms),
        run_delay_ms=float(board.run_delay_ms),
        balance=bool(board.balance),
    )


def delivery_of(robot: RobotConfig, controller: str) -> str:
    """``robot.delivery``, or the controller's own way when null: a skill plays on the board, a CPG is streamed."""
    if robot.delivery is not None:
        return robot.delivery
    return SKILL if controller == "skill" and robot.board is not None else STREAM


def check_delivery(robot: RobotConfig, controller: str) -> str:
    """The delivery of a trial, checked against its robot and controller; ConfigError naming the key."""
    if robot.delivery is not None and robot.delivery not in DELIVERIES:
        raise ConfigError(f"robot.delivery must be one of {', '.join(DELIVERIES)} or null, got {robot.delivery!r}")
    delivery = delivery_of(robot, controller)
    if delivery == STREAM:
        return delivery
    if robot.board is None or robot.firmware is None:
        raise ConfigError(
            f"robot.delivery=skill needs a robot with an OpenCat board (robot.board and robot.firmware, e.g. "
            f"robot=bittle), got robot={robot.name!r}"
        )
    if robot.board.name not in SKILL_BOARDS:
        raise ConfigError(
            f"robot.board.name must be one of {', '.join(SKILL_BOARDS)} for a skill played on the board "
            f"(robot.delivery=skill), got {robot.board.name!r}"
        )
    if controller in HOST_LOOP:
        raise ConfigError(host_loop_refusal("cpg_feedback (or cpg_imu, the same controller from the IMU alone)"))
    return delivery


HOST_LOOP = ("cpg_feedback",)
"""Controllers (by the name their file gives) that close their loop through the host: no skill can play them."""


def host_loop_refusal(option: str) -> str:
    """Why ``robot.delivery=skill`` refuses ``controller=<option>``, naming the option as the user chose it."""
    return (
        f"robot.delivery=skill plays a fixed table on the board, which cannot close controller={option}'s loop "
        "through the host: use robot.delivery=stream, or controller=cpg"
    )


__all__ = [
    "DELIVERIES",
    "HOST_LOOP",
    "SKILL",
    "SKILL_BOARDS",
    "STREAM",
    "BoardSkill",
    "check_delivery",
    "delivery_of",
    "host_loop_refusal",
    "skill_pace",
]
