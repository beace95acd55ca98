"""One trial: a controller walking a robot in the physics engine, headless, from spawn to fall or time-out, as a
row of metrics.

A trial is a function of its checked spec and seed. Phases: spawn in the standing pose, settle for
``trial.settle_s`` holding the controller's first targets, then run for ``trial.duration_s``. Each control step
(``sim.control_every`` physics steps): apply the perturbations that are due, ask the controller for targets from
what the robot senses, command them (the world's actuator delays and rounds them), step the physics, sense once
(fall checks and metrics need no more). The loop knows the controller, the actuator and the perturbations only by
their interfaces (:mod:`sweep.trial.controllers`, :mod:`sweep.trial.actuator`, :mod:`sweep.trial.perturb`).
"""

from __future__ import annotations

import math
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sweep.trial.controllers import STANCE_SIGNAL, Controller, Sensed, build_controller
from sweep.trial.controllers.on_board import OnBoard
from sweep.trial.falls import FallLimits, fall_cause
from sweep.trial.metrics import Episode, episode_metrics
from sweep.trial.perturb import Perturbations
from sweep.trial.row import OUTCOME_COLUMNS, empty_row
from sweep.trial.spec import TrialSpec, trial_spec
from sweep.trial.world import World, close_worlds, get_world

ROW_COLUMNS = tuple(OUTCOME_COLUMNS)
"""Columns of the row a trial returns (the sweep adds keys, config columns and provenance)."""

Observer = Callable[[World, float], None]
"""Called after every control step of the run phase with the world and the time since the controller started (s).
An observer with a true ``renders`` attribute draws the world: its trial's world has its visual shapes."""


@dataclass
class Recording:
    """Time series of the run phase, one row per control step (``trial.record: true``)."""

    t: np.ndarray  # (n,) s since the controller started
    pos: np.ndarray  # (n, 3) m
    rpy: np.ndarray  # (n, 3) rad
    feet: np.ndarray  # (n, 4) bool
    targets: np.ndarray  # (n, 8) commanded hip (4) then knee (4) angles, URDF space, rad
    angles: np.ndarray  # (n, 8) measured hip then knee angles, rad
    state: dict[str, np.ndarray]  # the controller's named state per step, e.g. cpg_x, cpg_y (n, 4)


def _check_finite(pos: tuple, rpy: tuple, steps: int) -> None:
    if not math.isfinite(sum(pos) + sum(rpy)):
        raise FloatingPointError(f"non-finite base state at step {steps}: pos={pos}, rpy={rpy}")


def run_trial(cfg, seed: int) -> dict[str, object]:
    """Run one trial of a resolved config (DictConfig or plain dict) with ``seed``; return its row of metrics.

    A bad config raises ConfigError before any step. Anything that goes wrong while stepping (including
    non-finite state) returns a row with ``status = "error"`` and the error text.
    """
    row, _ = simulate(trial_spec(cfg), seed)
    return row


def simulate(
    spec: TrialSpec,
    seed: int,
    observer: Observer | None = None,
    record: bool | None = None,
    world: World | None = None,
) -> tuple[dict[str, object], Recording | None]:
    """Run the trial of ``spec``; return (row, recording). ``record`` defaults to ``spec.trial.record``.

    ``world`` defaults to this process's cached headless world for the robot and physics (``sweep.show``
    passes a GUI world).
    """
    wall0 = time.perf_counter()
    record = spec.trial.record if record is None else record
    if world is None:  # ConfigError (joint names, URDF) before any step
        world = get_world(spec.robot, spec.sim, visual=bool(getattr(observer, "renders", False)))
    row = empty_row()
    row.update(body_length_m=world.body_length_m, mass_kg=world.mass_kg)
    try:
        rec = _episode(spec, seed, world, row, observer, record)
    except Exception as exc:  # a failed trial is a row with its error; the sweep goes on
        row.update(status="error", error=f"{type(exc).__name__}: {exc}", fell=False)
        row["error"] += "\n" + "".join(traceback.format_exception(exc)[-3:])
        close_worlds()  # never reuse a world in an unknown state
        rec = None
    row["wall_s"] = time.perf_counter() - wall0
    return row, rec


def _sensed(t: float, pos: tuple, rpy: tuple, feet: list[bool], angles: list[float]) -> Sensed:
    return Sensed(t, pos, rpy, tuple(feet), tuple(angles))


@dataclass
class _Settled:
    """What the robot sensed when the settle phase ended (the run starts from it), and the fall it showed (None
    while up)."""

    pos: tuple
    rpy: tuple
    feet: list[bool]
    angles: list[float]
    cause: str | None = None


class Sample(NamedTuple):
    """What one control step of the run phase leaves, after the physics stepped."""

    pos: tuple  # base position, m
    rpy: tuple  # base roll, pitch, yaw, rad
    feet: list[bool]  # foot contacts, legs in order
    stance_signal: np.ndarray  # (4,) the controller's STANCE_SIGNAL of the command the motors track (NaN if none)
    angles: list[float]  # measured angles of the driven joints, rad
    applied: np.ndarray  # the targets the motors track, rad


@dataclass
class _RunResult:
    """What the run phase leaves: one sample per control step and how the episode ended."""

    samples: list[Sample]
    commanded: list[np.ndarray]  # the controller's targets per step (with ``record``), rad
    states: list[dict[str, np.ndarray]]  # the controller's named state per step (with ``record``)
    energy_j: float  # the joints' work over the run phase, J
    cause: str | None  # the fall's cause, None if the robot stayed up
    fall_t: float  # s since the controller started when it fell (0 for a fall while settling), NaN if it did not


Targets = Callable[[Sensed], np.ndarray]
"""The joint targets (rad) of one control step of the run phase, from what the robot sensed."""


def _inject_fault(fault: str) -> None:
    """``trial.fault``: fail the way the harness must survive (an exception, a worker that exits)."""
    if fault == "raise":
        raise RuntimeError("fault injected by trial.fault=raise")
    if fault == "exit":
        os._exit(70)  # simulates a trial that kills its worker process


def _non_finite_from(targets: Targets, t_s: float) -> Targets:
    """``trial.fault=nan``: ``targets``, but non-finite from ``t_s`` (s since the controller started) on."""

    def faulty(sensed: Sensed) -> np.ndarray:
        q = targets(sensed)
        return np.full_like(q, np.nan) if sensed.t_s >= t_s else q

    return faulty


def _fall_limits(spec: TrialSpec) -> FallLimits:
    fall = spec.sim.fall
    return FallLimits(
        h_min_m=fall.h_min_frac * spec.robot.nominal_height_m,
        roll_max_rad=fall.roll_max_rad,
        pitch_max_rad=fall.pitch_max_rad,
        body_contact=fall.body_contact,
    )


def _controller(spec: TrialSpec) -> Controller:
    """The trial's controller: the host's side of a gait the board plays (``robot.delivery=skill``) or the one
    the host runs."""
    if spec.onboard is not None:
        return OnBoard(spec.onboard, spec.robot)
    return build_controller(spec.controller, spec.robot)


def _episode(
    spec: TrialSpec, seed: int, world: World, row: dict, observer: Observer | None, record: bool
) -> Recording | None:
    """One episode into ``row``: set up, settle, run, then the run's arrays, its metrics and outcome."""
    _inject_fault(spec.trial.fault)
    controller = _controller(spec)
    controller.reset(seed)
    perturb = Perturbations(spec.perturb, seed)
    limits = _fall_limits(spec)
    world.reset(tuple(spec.trial.spawn_rpy))
    row.update(perturb.setup(world))  # the trial's mass with any payload, the push's impulse, drawn values
    pos, rpy, feet, _ = world.sense()
    world.hold(controller.targets(_sensed(0.0, pos, rpy, feet, [])), controller.state())
    start = _settle(spec, world, limits, _Settled(pos, rpy, feet, []))
    targets = _start_run(spec, world, controller, start)
    run = _run(spec, world, controller, targets, perturb, limits, start, observer, record)
    ep, angles, applied = _arrays(run, start, spec.control_dt)
    row.update(_outcome(spec, world, controller.transient_s, ep, angles, applied, run))
    return _recording(ep, angles, run) if record else None


def _settle(spec: TrialSpec, world: World, limits: FallLimits, state: _Settled) -> _Settled:
    """Settle for ``trial.settle_s`` holding the controller's first targets; a robot that falls here fell at t = 0."""
    every = spec.sim.control_every
    for _ in range(round(spec.trial.settle_s / spec.control_dt)):
        _, state.angles = world.advance(every)
        state.pos, state.rpy, state.feet, body_touching = world.sense()
        _check_finite(state.pos, state.rpy, world.steps)
        state.cause = fall_cause(state.pos[2], state.rpy[0], state.rpy[1], body_touching, limits)
        if state.cause is not None:
            break
    return state


def _start_run(spec: TrialSpec, world: World, controller: Controller, start: _Settled) -> Targets:
    """Start the run phase: a gait played on the board starts there (its targets are then the board's); the
    servos' limits and the board's pace are counted from here. Returns where each step's targets come from."""
    world.count_saturation()
    if not controller.plays_on_board:
        targets = controller.targets
    else:
        if start.cause is None:
            world.play(controller.play())
        targets = _board_targets(world)
    if spec.trial.fault == "nan":  # non-finite targets half-way through the run
        targets = _non_finite_from(targets, round(spec.trial.duration_s / spec.control_dt) // 2 * spec.control_dt)
    return targets


def _board_targets(world: World) -> Targets:
    """The targets the board writes to the servos (a gait played on the board: the host sends none)."""
    return lambda sensed: world.applied_targets[:8]


def _run(
    spec: TrialSpec,
    world: World,
    controller: Controller,
    targets: Targets,
    perturb: Perturbations,
    limits: FallLimits,
    start: _Settled,
    observer: Observer | None,
    record: bool,
) -> _RunResult:
    """Run for ``trial.duration_s`` unless the robot fell while settling; stop at a fall.

    Each control step: the perturbations due, the ``targets`` from what was sensed, the command (unless the board
    plays the gait), the physics (summing the joints' work), one sense and the fall check. A sample pairs the feet
    with the controller state of the command the motors track. This loop runs once per control step: keep it free
    of extra calls.
    """
    control_dt, every = spec.control_dt, spec.sim.control_every
    n_run = round(spec.trial.duration_s / control_dt)
    pos, rpy, feet, angles, cause = start.pos, start.rpy, start.feet, start.angles, start.cause
    fall_t = 0.0 if cause is not None else math.nan
    samples: list[Sample] = []
    commanded: list[np.ndarray] = []
    states: list[dict[str, np.ndarray]] = []
    energy = 0.0
    no_signal = np.full(4, math.nan)
    hosted = not controller.plays_on_board  # the host sends each step's targets
    for k in range(n_run if cause is None else 0):
        t = k * control_dt
        for event in perturb.due(t):
            event(world)
        q = targets(_sensed(t, pos, rpy, feet, angles))
        if not math.isfinite(float(q.sum())):
            raise FloatingPointError(
                f"non-finite joint targets from controller {spec.controller.name!r} at t={t:.3f} s"
            )
        state = controller.state()
        if hosted:
            world.command(q, state)
        work, angles = world.advance(every)
        energy += work
        pos, rpy, feet, body_touching = world.sense()
        _check_finite(pos, rpy, world.steps)
        stance = world.applied_tag.get(STANCE_SIGNAL, no_signal)
        samples.append(Sample(pos, rpy, feet, stance, angles, world.applied_targets))
        if record:
            commanded.append(q)
            states.append(state)
        if observer is not None:
            observer(world, t + control_dt)
        cause = fall_cause(pos[2], rpy[0], rpy[1], body_touching, limits)
        if cause is not None:
            fall_t = t + control_dt
            break
    return _RunResult(samples, commanded, states, energy, cause, fall_t)


def _arrays(run: _RunResult, start: _Settled, control_dt: float) -> tuple[Episode, np.ndarray, np.ndarray]:
    """(episode, measured angles (n, 8), applied targets (n, 8)) from the run's samples; rad for the angles."""
    n = len(run.samples)
    cols = Sample(*zip(*run.samples, strict=True)) if n else Sample(*[()] * len(Sample._fields))
    ep = Episode(
        t=(np.arange(n) + 1) * control_dt,
        pos=np.array(cols.pos, dtype=float).reshape(n, 3),
        rpy=np.array(cols.rpy, dtype=float).reshape(n, 3),
        feet=np.array(cols.feet, dtype=bool).reshape(n, 4),
        stance_signal=np.array(cols.stance_signal, dtype=float).reshape(n, 4),
        start_pos=np.array(start.pos),
        start_yaw=start.rpy[2],
        energy_j=run.energy_j,
    )
    angles = np.array(cols.angles, dtype=float).reshape(n, -1)[:, :8] if n else np.empty((0, 8))
    applied = np.array(cols.applied, dtype=float).reshape(n, -1)[:, :8] if n else np.empty((0, 8))
    return ep, angles, applied


def _outcome(
    spec: TrialSpec,
    world: World,
    transient_s: float,
    ep: Episode,
    angles: np.ndarray,
    applied: np.ndarray,
    run: _RunResult,
) -> dict[str, object]:
    """The episode's part of the row: gait and actuator metrics, tracking error (rad), status and fall."""
    out = episode_metrics(
        ep, spec.robot.nominal_height_m, world.body_length_m, world.mass_kg, spec.sim.gravity, skip_s=transient_s
    )
    out["tracking_rms_rad"] = float(np.sqrt(np.mean((angles - applied) ** 2))) if len(ep.t) else math.nan
    out.update(world.actuator_metrics())
    fell = run.cause is not None
    out.update(
        status="fell" if fell else "ok",
        error="",
        fell=fell,
        fall_time_s=run.fall_t,
        fall_cause=run.cause or "",
        sim_steps=world.steps,
    )
    return out


def _recording(ep: Episode, angles: np.ndarray, run: _RunResult) -> Recording:
    n = len(ep.t)
    names = run.states[0].keys() if run.states else ()
    return Recording(
        t=ep.t,
        pos=ep.pos,
        rpy=ep.rpy,
        feet=ep.feet,
        targets=np.array(run.commanded, dtype=float).reshape(n, -1)[:, :8],
        angles=angles,
        state={name: np.array([s[name] for s in run.states], dtype=float) for name in names},
    )


__all__ = ["ROW_COLUMNS", "Observer", "Recording", "empty_row", "run_trial", "simulate"]
