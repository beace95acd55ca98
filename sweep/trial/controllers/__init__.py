"""Controllers: what turns the time and the robot's senses into joint targets. ``controller=<name>`` selects one.

Each entry of :data:`CONTROLLERS` names the schema of its ``controller`` group, the other groups it reads, how
its spec is checked (before any trial) and how it is built in a worker. The trial loop sees only the
:class:`~sweep.trial.controllers.base.Controller` interface.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sweep.config.errors import ConfigError
from sweep.config.schema import RobotConfig
from sweep.config.typed import typed
from sweep.trial.controllers.base import STANCE_SIGNAL, Controller, Sensed
from sweep.trial.controllers.feedback_cpg import FeedbackCpg, FeedbackCpgConfig, check_feedback_cpg
from sweep.trial.controllers.open_loop_cpg import CpgSpec, OpenLoopCpg, OpenLoopCpgConfig, check_cpg
from sweep.trial.controllers.petoi_skill import Skill, SkillConfig, SkillPlayer, check_skill

CONTROLLER_GROUPS = ("gait", "cpg", "mapping")
"""Trial groups that only some controllers read (every trial reads robot, sim, trial and perturb)."""


@dataclass(frozen=True)
class ControllerType:
    schema: type  # dataclass of the keys of the controller group
    check: Callable[[Any, dict[str, Any], float], Any]  # (typed group, plain trial config, control dt s) -> spec
    build: Callable[[Any, RobotConfig], Controller]  # (spec, robot) -> a controller, in the worker
    reads: tuple[str, ...]  # which of CONTROLLER_GROUPS it reads: a grid or search over another one changes nothing
    like: bool = False  # check takes like=(groups checked before, their spec, control dt s) and reuses what it shares


CONTROLLERS: dict[str, ControllerType] = {
    "cpg": ControllerType(OpenLoopCpgConfig, check_cpg, OpenLoopCpg, CONTROLLER_GROUPS, like=True),
    "skill": ControllerType(SkillConfig, check_skill, SkillPlayer, ()),
    "cpg_feedback": ControllerType(FeedbackCpgConfig, check_feedback_cpg, FeedbackCpg, CONTROLLER_GROUPS, like=True),
}


def check_reaches(keys: list[str], controller: str, where: str) -> None:
    """ConfigError naming the first of ``keys`` (dotted) in a group that ``controller`` does not read: swept or
    searched, it would run the same trial under other names."""
    reads = CONTROLLERS[controller].reads
    for key in keys:
        group = key.split(".", 1)[0]
        if group in CONTROLLER_GROUPS and group not in reads:
            read = ", ".join(reads) if reads else "none of " + ", ".join(CONTROLLER_GROUPS)
            remedy = (
                f"take it out with ~search.space.{key}, or search keys it reads (controller.*)"
                if where.startswith("search")
                else "vary keys it reads (grid.axes.controller.*), or grid=none"
            )
            raise ConfigError(
                f"{where}.{key}: controller={controller} does not read the {group} group (it reads {read}), so "
                f"every value would run the same trial: {remedy}"
            )


@dataclass(frozen=True)
class ControllerSpec:
    """A checked controller: its name and the spec its builder takes."""

    name: str
    spec: Any


def controller_type(group: Any, key: str = "controller") -> ControllerType:
    """The entry named by a ``controller`` group; ConfigError listing the known ones."""
    name = group.get("name") if isinstance(group, dict) else None
    if name not in CONTROLLERS:
        raise ConfigError(f"{key}.name must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    return CONTROLLERS[name]


def check_controller(
    groups: dict[str, Any], control_dt: float, like: tuple[dict[str, Any], ControllerSpec, float] | None = None
) -> ControllerSpec:
    """Check the ``controller`` group (and the groups it reads) of a plain trial config, for a control period (s).

    ``like``: (the plain groups of a config checked before, its controller spec, its control period in s): a
    controller of the same name that can (:attr:`ControllerType.like`) takes from it the groups it shares.
    """
    kind = controller_type(groups["controller"])
    own = typed(groups["controller"], kind.schema, "controller")
    if kind.like and like is not None and like[1].name == own.name:
        return ControllerSpec(own.name, kind.check(own, groups, control_dt, like=(like[0], like[1].spec, like[2])))
    return ControllerSpec(own.name, kind.check(own, groups, control_dt))


def network_spec(spec: ControllerSpec) -> CpgSpec | None:
    """The CPG network a controller runs (open loop or with feedback), or None for a controller without one."""
    inner = spec.spec
    inner = getattr(inner, "cpg", inner)
    return inner if isinstance(inner, CpgSpec) else None


def inputs_key(spec: ControllerSpec) -> str:
    """What a controller reads beyond its config, for the trial key: "" for the config alone, or a digest of the
    table a user's skill file holds (its path alone would keep an edited file's old results)."""
    skill = getattr(spec.spec, "skill", None)
    return f"/{skill.name}:{skill.digest()}" if isinstance(skill, Skill) and not skill.shipped else ""


def build_controller(spec: ControllerSpec, robot: RobotConfig) -> Controller:
    """The controller of a checked spec, for one robot."""
    return CONTROLLERS[spec.name].build(spec.spec, robot)


__all__ = [
    "CONTROLLERS",
    "CONTROLLER_GROUPS",
    "STANCE_SIGNAL",
    "Controller",
    "ControllerSpec",
    "CpgSpec",
    "Sensed",
    "build_controller",
    "check_controller",
    "check_reaches",
    "inputs_key",
    "controller_type",
    "network_spec",
]
