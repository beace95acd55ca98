"""The checked trial spec: a resolved config's trial groups, typed by the schemas and range-checked.

:func:`trial_spec` is the one check of a trial: the sweep runs it once per cell before any trial and hands the
resulting :class:`TrialSpec` to the workers. Every error names the dotted key, what was expected and what was found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

import cpg
from opencat.gait import (
    BIBOARD_LOOP_MS,
    BIBOARD_LOOP_RANGE_MS,
    NYBOARD_PASS_MS,
    NYBOARD_PASS_RANGE_MS,
    RUN_DELAY_RANGE_MS,
)
from opencat.motion import BOARDS, PASS_RANGE_S
from sweep.config.errors import ConfigError
from sweep.config.schema import (
    FAULTS,
    TRIAL_GROUPS,
    BoardConfig,
    PerturbConfig,
    RobotConfig,
    SimConfig,
    TrialConfig,
)
from sweep.config.typed import CONTROL_PERIOD, fail, positive, steps_per, typed
from sweep.trial.controllers import ControllerSpec, check_controller
from sweep.trial.controllers.on_board import board_skill
from sweep.trial.delivery import SKILL, STREAM, BoardSkill, check_delivery, delivery_of
from sweep.trial.joint_map import clamp_refusal
from sweep.trial.motor import check_motor
from sweep.trial.perturb import NotApplicable, PerturbSpec, check_board_played, check_perturb


@dataclass(frozen=True)
class TrialSpec:
    """Everything one trial needs, typed and checked."""

    controller: ControllerSpec
    robot: RobotConfig
    sim: SimConfig
    trial: TrialConfig
    perturb: PerturbSpec  # the perturb group, checked, with what it needs of the trial
    control_dt: float  # s, sim.dt * sim.control_every
    delivery: str = STREAM  # how the gait reaches the board: stream | skill (robot.delivery, resolved)
    onboard: BoardSkill | None = None  # the table the board plays (delivery skill)


def trial_config(cfg: DictConfig | dict) -> dict[str, Any]:
    """The part of a resolved config that defines a trial, as plain data (the groups in TRIAL_GROUPS)."""
    if not isinstance(cfg, DictConfig):
        cfg = OmegaConf.create(cfg)
    missing = [g for g in TRIAL_GROUPS if g not in cfg]
    if missing:
        raise ConfigError(f"{missing[0]} must be a config group, got nothing (a trial needs {', '.join(TRIAL_GROUPS)})")
    return {g: OmegaConf.to_container(cfg[g], resolve=True) for g in TRIAL_GROUPS}


def trial_spec(
    cfg: DictConfig | dict, like: tuple[dict[str, Any], TrialSpec] | None = None, allow_clamp: bool = False
) -> TrialSpec:
    """Check the trial part of a resolved config and return its typed form. Raises ConfigError naming the key.

    ``like``: (the plain groups of a config already checked, its spec): a robot, sim, trial or perturb group that
    is the very object it was there is taken from that spec rather than typed and checked again (a grid's cells
    share the groups no axis sets: 10^4 cells are checked in seconds), and so are the controller's groups it
    shares (:func:`sweep.trial.controllers.check_controller`). The relations between groups are checked every time.

    ``allow_clamp``: keep a board-played table whose angles need clamping past CLAMP_TOLERANCE_DEG (the replay's
    ``--allow-clamp``); a sweep refuses it (:func:`sweep.trial.joint_map.clamp_refusal`).
    """
    groups = trial_config(cfg) if isinstance(cfg, DictConfig) else cfg
    for group in TRIAL_GROUPS:
        if groups.get(group) is None:
            raise ConfigError(f"{group} must be a config group, got nothing")

    def same(group: str) -> bool:
        return like is not None and groups[group] is like[0].get(group)

    if same("robot"):
        robot = like[1].robot
    else:
        robot = typed(groups["robot"], RobotConfig, "robot")
        check_robot(robot)
    sim = like[1].sim if same("sim") else check_sim(typed(groups["sim"], SimConfig, "sim"))
    trial = like[1].trial if same("trial") else check_trial(typed(groups["trial"], TrialConfig, "trial"))
    if all(same(g) for g in ("robot", "sim", "trial", "perturb")):
        perturb = like[1].perturb
    else:
        perturb = check_perturb(typed(groups["perturb"], PerturbConfig, "perturb"), robot, sim, trial)
    if robot.motor.time_constant_s < sim.dt:
        raise ConfigError(
            f"robot.motor.time_constant_s must be >= sim.dt ({sim.dt!r} s; the engine's gain dt/tau must be <= 1), "
            f"got {robot.motor.time_constant_s!r}"
        )
    control_dt = sim.dt * sim.control_every
    controller = check_controller(
        groups, control_dt, None if like is None else (like[0], like[1].controller, like[1].control_dt)
    )
    delivery = check_delivery(robot, controller.name)
    if delivery == SKILL:
        check_board_played(perturb.config)
    onboard = board_skill(controller.name, controller.spec, robot) if delivery == SKILL else None
    if onboard is not None and not allow_clamp:
        refusal = clamp_refusal(onboard.clamped, onboard.worst_clamp_deg, f"the {robot.board.name}'s skill")
        if refusal:  # export and the replay refuse the same table
            raise ConfigError(
                f"robot.delivery=skill: {refusal}: smaller amplitudes or other bases "
                "(mapping.hip_range, mapping.knee_range, mapping.hip_base, mapping.knee_base)"
            )
    if trial.settle_s > 0:
        steps_per("trial.settle_s", trial.settle_s, CONTROL_PERIOD, control_dt)
    steps_per("trial.duration_s", trial.duration_s, CONTROL_PERIOD, control_dt)
    if robot.motor.latency_s > 0:
        steps_per("robot.motor.latency_s", robot.motor.latency_s, "sim.dt", sim.dt)
    return TrialSpec(controller, robot, sim, trial, perturb, control_dt, delivery, onboard)


def not_applicable(cfg: DictConfig | dict) -> str | None:
    """Why a config's perturbations have nothing to act on in its delivery (:class:`NotApplicable`'s reason), or
    None.

    Cheap (no skill table is sampled): the robustness suite asks it of every condition. Any other error of the
    config is left to :func:`trial_spec`.
    """
    groups = trial_config(cfg) if isinstance(cfg, DictConfig) else cfg
    try:
        robot = typed(groups["robot"], RobotConfig, "robot")
        if delivery_of(robot, str((groups.get("controller") or {}).get("name"))) != SKILL:
            return None
        check_board_played(typed(groups["perturb"], PerturbConfig, "perturb"))
    except NotApplicable as exc:
        return exc.reason
    except ConfigError:
        return None
    return None


def check_board(board: BoardConfig) -> None:
    """Range checks of ``robot.board``: the board, its L-move pass time and its skill loop (opencat.gait)."""
    if board.pass_s is not None:
        positive("robot.board.pass_s", board.pass_s)
        lo, hi = PASS_RANGE_S
        if not lo <= board.pass_s <= hi:
            fail("robot.board.pass_s", f"null or within {lo:g}..{hi:g} s (opencat.motion.PASS_RANGE_S)", board.pass_s)
    for key, default, (lo, hi), source in (
        ("loop_ms", BIBOARD_LOOP_MS, BIBOARD_LOOP_RANGE_MS, "opencat.gait.BIBOARD_LOOP_RANGE_MS"),
        ("skill_pass_ms", NYBOARD_PASS_MS, NYBOARD_PASS_RANGE_MS, "opencat.gait.NYBOARD_PASS_RANGE_MS"),
    ):
        value = getattr(board, key)
        if value is not None and not (_real(value) and value >= 0):
            fail(
                f"robot.board.{key}",
                f"null (= {default:g}) or a finite number of ms >= 0 (plausible {lo:g}-{hi:g})",
                value,
            )
        if key == "skill_pass_ms" and value == 0:
            fail("robot.board.skill_pass_ms", "> 0 ms (a loop pass takes time)", value)
        if value is not None and not lo <= value <= hi:
            fail(
                f"robot.board.{key}",
                f"null (= {default:g}) or within {lo:g}..{hi:g} ms ({source}, the plausible range)",
                value,
            )
    lo, hi = RUN_DELAY_RANGE_MS
    delay = board.run_delay_ms
    if not (_real(delay) and lo <= delay <= hi and delay == int(delay)):
        fail(
            "robot.board.run_delay_ms",
            f"a whole number of ms within {lo:g}..{hi:g} (the firmware's int runDelay)",
            delay,
        )
    if not (_real(board.link_latency_s) and board.link_latency_s >= 0):
        fail("robot.board.link_latency_s", "a finite number of s >= 0", board.link_latency_s)


def _real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_sim(sim: SimConfig) -> SimConfig:
    """Range checks of the physics group; returns it."""
    positive("sim.dt", sim.dt)
    if sim.control_every < 1:
        fail("sim.control_every", "an integer >= 1", sim.control_every)
    positive("sim.gravity", sim.gravity, allow_zero=True)
    positive("sim.ground_friction", sim.ground_friction, allow_zero=True)
    if sim.solver_iterations < 1:
        fail("sim.solver_iterations", "an integer >= 1", sim.solver_iterations)
    f = sim.fall
    if not 0 < f.h_min_frac < 1:
        fail("sim.fall.h_min_frac", "between 0 and 1 (a fraction of robot.nominal_height_m)", f.h_min_frac)
    positive("sim.fall.roll_max_rad", f.roll_max_rad)
    positive("sim.fall.pitch_max_rad", f.pitch_max_rad)
    return sim


def check_trial(trial: TrialConfig) -> TrialConfig:
    """Range checks of the trial group; returns it."""
    positive("trial.settle_s", trial.settle_s, allow_zero=True)
    positive("trial.duration_s", trial.duration_s)
    if len(trial.spawn_rpy) != 3 or not all(math.isfinite(v) for v in trial.spawn_rpy):
        fail("trial.spawn_rpy", "three finite angles [roll, pitch, yaw] in rad", list(trial.spawn_rpy))
    if trial.fault not in FAULTS:
        fail("trial.fault", f"one of {', '.join(FAULTS)}", trial.fault)
    return trial


def check_robot(robot: RobotConfig) -> None:
    """Range checks of a robot description (joint and link names are checked when the world is built)."""
    if set(robot.legs) != set(cpg.LEGS):
        fail("robot.legs", f"exactly the legs {', '.join(cpg.LEGS)}", sorted(robot.legs))
    for leg, spec in robot.legs.items():
        for joint in ("hip", "knee"):
            sign = getattr(spec, f"{joint}_sign")
            if sign not in (-1.0, 1.0):
                fail(f"robot.legs.{leg}.{joint}_sign", "+1 or -1", sign)
    positive("robot.spawn_height_m", robot.spawn_height_m)
    positive("robot.nominal_height_m", robot.nominal_height_m)
    m = robot.motor
    positive("robot.motor.force_nm", m.force_nm)
    positive("robot.motor.time_constant_s", m.time_constant_s)
    positive("robot.motor.velocity_gain", m.velocity_gain, allow_zero=True)
    if m.max_speed_rad_s is not None:
        positive("robot.motor.max_speed_rad_s", m.max_speed_rad_s)
    positive("robot.motor.latency_s", m.latency_s, allow_zero=True)
    positive("robot.motor.resolution_rad", m.resolution_rad, allow_zero=True)
    check_motor(robot)  # the model, its gains, the envelope and the feasibility limits
    if robot.board is not None:
        if robot.board.name not in BOARDS:
            fail("robot.board.name", f"one of {', '.join(BOARDS)}", robot.board.name)
        check_board(robot.board)
        if robot.board.link_latency_s > m.latency_s:  # the host link's share of the command's dead time
            fail(
                "robot.board.link_latency_s",
                f"at most robot.motor.latency_s ({m.latency_s:g} s), the dead time it is a share of",
                robot.board.link_latency_s,
            )
    if robot.body_length.axis not in ("x", "y", "z"):
        fail("robot.body_length.axis", "x, y or z", robot.body_length.axis)
    for name in ("foot_friction", "foot_spinning_friction", "foot_stiffness", "foot_damping"):
        value = getattr(robot, name)
        if value is not None:
            positive(f"robot.{name}", value, allow_zero=name == "foot_spinning_friction")
    if (robot.foot_stiffness is None) != (robot.foot_damping is None):
        fail("robot.foot_damping", "set together with robot.foot_stiffness (both or neither)", robot.foot_damping)
