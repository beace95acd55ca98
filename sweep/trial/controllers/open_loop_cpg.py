"""The paper's controller: four coupled Hopf oscillators (``cpg`` group), a gait's coupling (``gait``), mapped to
hip and knee angles (``mapping``, equations 4-5) and converted to the robot's joints. Open loop: it senses only
the clock."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import MISSING

import cpg
from sweep.config.compose import gait_coupling, options
from sweep.config.errors import ConfigError
from sweep.config.schema import CpgConfig, GaitConfig, MappingConfig, RobotConfig
from sweep.config.typed import CONTROL_PERIOD, fail, positive, steps_per, typed
from sweep.trial.controllers.base import STANCE_SIGNAL, Controller, Sensed
from sweep.trial.robot import JointConversion

GAIT_SKIP_S = 1.0
"""s after the start that gait statistics skip at least: the oscillators' transient from their random start."""


@dataclass
class OpenLoopCpgConfig:
    """``controller=cpg``: no keys of its own; the network is the ``cpg``, ``gait`` and ``mapping`` groups."""

    name: str = MISSING


@dataclass(frozen=True)
class CpgSpec:
    """The checked network, gait and mapping of a trial."""

    gait: str
    coupling: np.ndarray  # (4, 4)
    hopf: cpg.HopfParams
    cpg_dt: float  # s, integration step
    integrator: str
    init_scale: float
    mapping: cpg.MappingParams


CpgLike = tuple[dict[str, Any], CpgSpec, float]
"""(plain trial groups already checked, their :class:`CpgSpec`, their control period in s): ``check_cpg(like=)``."""


def check_cpg(
    own: OpenLoopCpgConfig, groups: dict[str, Any], control_dt: float, like: CpgLike | None = None
) -> CpgSpec:
    """The ``gait``, ``cpg`` and ``mapping`` groups of a plain trial config, checked for a control period of
    ``control_dt`` s (a whole number of CPG steps); ConfigError naming the key.

    ``like``: (the plain groups of a config checked before, its spec, its control period in s): a gait or mapping
    group that is the very object it was there is taken from that spec, as is the cpg group at the same control
    period (a grid's cells share the groups no axis sets).
    """

    def same(group: str) -> bool:
        return like is not None and groups[group] is like[0].get(group)

    if same("gait"):
        name, K = like[1].gait, like[1].coupling
    else:
        name, K = check_gait(groups["gait"])
    if same("cpg") and control_dt == like[2]:
        hopf, cpg_dt, integrator, init_scale = like[1].hopf, like[1].cpg_dt, like[1].integrator, like[1].init_scale
    else:
        c = typed(groups["cpg"], CpgConfig, "cpg")
        try:
            hopf = cpg.HopfParams(**{f.name: getattr(c, f.name) for f in dataclasses.fields(cpg.HopfParams)})
        except ValueError as exc:
            raise ConfigError(f"cpg.{exc}") from None
        if c.integrator not in cpg.INTEGRATORS:
            fail("cpg.integrator", f"one of {', '.join(cpg.INTEGRATORS)}", c.integrator)
        positive("cpg.dt", c.dt)
        positive("cpg.init_scale", c.init_scale)
        steps_per(CONTROL_PERIOD, control_dt, "cpg.dt", c.dt)
        cpg_dt, integrator, init_scale = c.dt, c.integrator, c.init_scale
    if same("mapping"):
        mapping = like[1].mapping
    else:
        m = typed(groups["mapping"], MappingConfig, "mapping")
        try:
            mapping = cpg.MappingParams(**dataclasses.asdict(m))
        except ValueError as exc:
            raise ConfigError(f"mapping.{exc}") from None
    return CpgSpec(name, K, hopf, cpg_dt, integrator, init_scale, mapping)


def check_gait(group: dict[str, Any]) -> tuple[str, np.ndarray]:
    """The ``gait`` group: its name and its (4, 4) coupling, which a shipped gait's name must match."""
    gait = typed(group, GaitConfig, "gait")
    try:
        K = cpg.validate_coupling(gait.coupling, source=f"gait.coupling (gait {gait.name!r})")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if gait.name in options("gait") and not np.array_equal(gait_coupling(gait.name), K):
        raise ConfigError(
            f"gait.name must match gait.coupling: {gait.name!r} names conf/gait/{gait.name}.yaml, whose matrix "
            "differs (choose the gait with gait=<name>, or give a new gait its own name)"
        )
    return gait.name, K


class OpenLoopCpg(Controller):
    """The CPG as a controller: its state advances by whole ``cpg.dt`` steps to the time it is asked for."""

    def __init__(self, spec: CpgSpec, robot: RobotConfig) -> None:
        self.spec = spec
        self.net = cpg.HopfNetwork(spec.hopf, spec.coupling, spec.integrator)
        self.conversion = JointConversion.of(robot)
        self.transient_s = max(GAIT_SKIP_S, spec.hopf.ramp_s)  # and the amplitude ramp, if any
        self.x = self.y = np.zeros(4)
        self._steps = 0

    def reset(self, seed: int) -> None:
        """Start from the seed's initial state; the integrator is compiled (or loaded) here, not at a step."""
        self.x, self.y = cpg.initial_state(seed, self.spec.init_scale)
        self.x, self.y = self.net.advance(self.x, self.y, self.spec.cpg_dt, 0)
        self._steps = 0

    def targets(self, sensed: Sensed) -> np.ndarray:
        t = sensed.t_s
        due = round(t / self.spec.cpg_dt)
        if due > self._steps:
            self.x, self.y = self.net.advance(self.x, self.y, self.spec.cpg_dt, due - self._steps)
            self._steps = due
        hip, knee = cpg.joint_angles(*self.net.outputs(self.x, self.y, t), self.spec.mapping)
        return np.concatenate(self.conversion.model_angles(hip, knee))

    def state(self) -> dict[str, np.ndarray]:
        return {"cpg_x": self.x, STANCE_SIGNAL: self.y}  # the integrator returns new arrays: no copy needed
