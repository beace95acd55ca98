"""The gait as a skill the board plays (``replay --as-skill``, ``export``): the sweep's own table, for one board.

The table is the one a sweep's trial with ``robot.delivery=skill`` plays (:func:`sweep.trial.spec.trial_spec` of the
config with that delivery and the board's name): the CPG's limit cycle sampled at the board's frame pace
(:mod:`sweep.trial.controllers.skill_table`), or Petoi's table of controller=skill. Over the wire it is one ``K``
message, ``K`` + the firmware's skill array ``{period, roll, pitch, angleRatio, frames...}`` (int8) + ``~``; the
board stores it, eases into frame 0 and echoes (``k`` on a NyBoard, ``K`` on a BiBoard), then plays it with no
further traffic until the next command. :func:`c_array` writes it in the format of OpenCat's ``InstinctBittle*.h``
(what Petoi's Skill Composer exports), which ``controller.instinct=<file>`` reads back.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from opencat import protocol
from opencat.boards import BIBOARD, BOARD_NAMES, BUFFER_BYTES
from opencat.gait import DELAY_SHORT_MS, NYBOARD_PASSES_PER_FRAME
from opencat.skills import NAME, c_source, message_bytes, upload_s
from sweep.config.compose import compose_config
from sweep.config.errors import ConfigError
from sweep.config.identity import HARNESS_VERSION, cell_key
from sweep.trial.delivery import SKILL, BoardSkill
from sweep.trial.spec import trial_config, trial_spec

from .config_file import BITTLE_OVERRIDES

OPEN_LOOP = ("cpg", "skill")
"""Controllers whose gait is a fixed table: the CPG's limit cycle, or Petoi's skill."""
DEFAULT_NAME = "cpgF"
"""The C array's name: Petoi's names end in F for a forward gait (wkF, trF)."""


@dataclass(frozen=True)
class SkillPlan:
    """A config's gait as a skill for one board, checked."""

    skill: BoardSkill
    board: str  # biboard | nyboard
    config_key: str  # the sweep's cell key of the config
    controller: str
    tuned_on: str | None  # the robot the config was tuned on, if not one with a firmware section

    @property
    def array(self) -> list[int]:
        return self.skill.array

    @property
    def message(self) -> bytes:
        """What goes over the wire: ``K``, the array as int8 bytes, ``~``."""
        return protocol.binary_command(protocol.SKILL_DATA_TOKEN, self.array)

    def describe(self) -> list[str]:
        """Lines saying what the board will play and how long it takes."""
        sk, board = self.skill, self.board
        source = (
            f"the CPG's limit cycle, {sk.cycles} cycle(s) of {sk.source_period_s:.3f} s"
            if sk.source_period_s is not None
            else f"Petoi's {sk.name} table of the {board}"
        )
        pace = sk.pace
        step = (
            f"{pace.frame_s * 1e3:.1f} ms a frame ({DELAY_SHORT_MS:g} + {pace.run_delay_ms:g} ms delay + "
            f"{pace.loop_ms:g} ms loop)"
            if board == BIBOARD
            else f"{pace.frame_s * 1e3:.1f} ms a frame ({NYBOARD_PASSES_PER_FRAME} loop passes of {pace.pass_ms:g} ms)"
        )
        return [
            f"skill for the {board}: {sk.period} frames, {source}; {sk.clamped} angle(s) clamped to the safe limits",
            f"predicted cycle on the {board}: {sk.gait_cycle_s:.3f} s per gait cycle, table {sk.cycle_s:.3f} s "
            f"at {step}",
            f"K message {message_bytes(self.array) + 1} bytes (buffer {BUFFER_BYTES[board]}), "
            f"{upload_s(self.array) * 1e3:.0f} ms on the wire; gyro balance {'on' if pace.balance else 'off'} "
            "(robot.board.balance)",
        ]


def skill_plan(config: dict, board: str) -> SkillPlan:
    """The skill a board plays for ``config`` (trial groups as plain data); ConfigError naming what is wrong."""
    if board not in BOARD_NAMES:
        raise ConfigError(f"--board must be one of {', '.join(BOARD_NAMES)}, got {board!r}")
    cfg = copy.deepcopy(config)
    controller = cfg.get("controller", {}).get("name")
    if controller not in OPEN_LOOP:
        raise ConfigError(
            f"controller {controller!r} closes its loop through the robot's senses, but the board plays a fixed "
            f"table with no host in the loop: --as-skill and export take {' or '.join(OPEN_LOOP)} (the stream, "
            "without --as-skill, is for open-loop CPGs too)"
        )
    tuned_on = None
    if cfg.get("robot", {}).get("firmware") is None:  # tuned on another robot: the Bittle's description converts it
        tuned_on = cfg.get("robot", {}).get("name")
        cfg["robot"] = trial_config(compose_config(list(BITTLE_OVERRIDES)))["robot"]
    robot = cfg["robot"]
    if robot.get("board") is None:
        raise ConfigError("robot.board must name the Bittle's board (biboard or nyboard) for a skill, got null")
    robot["board"] = {**robot["board"], "name": board}
    robot["delivery"] = SKILL
    spec = trial_spec(cfg, allow_clamp=True)  # the caller refuses clamping with or without --allow-clamp
    assert spec.onboard is not None  # delivery skill
    return SkillPlan(spec.onboard, board, cell_key(config), controller, tuned_on)


def c_array(plan: SkillPlan, name: str = DEFAULT_NAME, source: str = "") -> str:
    """The skill as OpenCat's C source (:func:`opencat.skills.c_source`), with a comment saying where it came from."""
    if not NAME.fullmatch(name):
        raise ConfigError(f"--name must be a C identifier of at most 9 characters (k<name> on a NyBoard), got {name!r}")
    comment = [
        f"{name}: exported by `python -m bittle export` (harness {HARNESS_VERSION}) from "
        f"{source or 'a config'} (config {plan.config_key}), controller {plan.controller}",
        *plan.describe(),
        "{period, expected roll, expected pitch, angleRatio, frames...}; a frame is joints 8-15 (shoulders LF, RF,",
        "RB, LB, then knees LF, RF, RB, LB), degrees x angleRatio. Read back with controller.instinct=<this file>.",
        f"To keep it in the firmware, add {name} to the Instinct file's skill list (skillNameWithType and",
        "progmemPointer, as Petoi's Skill Composer does); `python -m bittle replay --as-skill` uploads it with K.",
    ]
    return c_source(name, plan.array, comment)


__all__ = ["DEFAULT_NAME", "SkillPlan", "c_array", "skill_plan"]
