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

import numpy as np

from sweep.trial.controllers import STANCE_SIGNAL, Sensed, build_controller
from sweep.trial.falls import FallLimits, fall_cause
from sweep.trial.metrics import Episode, episode_metrics
from sweep.trial.perturb import Perturbations
from sweep.trial.row import OUTCOME_COLUMNS, empty_row
from sweep.trial.spec import TrialSpec, trial_spec
from sweep.trial.world import World, close_worlds, get_world

ROW_COLUMNS = tuple(OUTCOME_COLUMNS)
"""Columns of the row a trial returns (the sweep adds keys, config columns and provenance)."""

Observer = Callable[[World, float], None]
"""Called after every control step of the run phase with the world and the time since the controller started (s)."""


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
    if world is None:
        world = get_world(spec.robot, spec.sim)  # ConfigError (joint names, URDF) before any step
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


def _episode(
    spec: TrialSpec, seed: int, world: World, row: dict, observer: Observer | None, record: bool
) -> Recording | None:
    sim, robot, trial = spec.sim, spec.robot, spec.trial
    if trial.fault == "raise":
        raise RuntimeError("fault injected by trial.fault=raise")
    if trial.fault == "exit":
        os._exit(70)  # simulates a trial that kills its worker process
    controller = build_controller(spec.controller, robot)
    controller.reset(seed)
    perturb = Perturbations(spec.perturb, seed)
    n_settle = round(trial.settle_s / spec.control_dt)
    n_run = round(trial.duration_s / spec.control_dt)
    every, control_dt = sim.control_every, spec.control_dt
    limits = FallLimits(
        h_min_m=sim.fall.h_min_frac * robot.nominal_height_m,
        roll_max_rad=sim.fall.roll_max_rad,
        pitch_max_rad=sim.fall.pitch_max_rad,
        body_contact=sim.fall.body_contact,
    )

    world.reset(tuple(trial.spawn_rpy))
    row.update(perturb.setup(world))  # the trial's mass with any payload, the push's impulse, drawn values
    pos, rpy, feet, _ = world.sense()
    world.hold(controller.targets(_sensed(0.0, pos, rpy, feet, [])), controller.state())

    # Settle: the controller's first targets held; a robot that falls here fell at t = 0.
    cause = None
    angles: list[float] = []
    for _ in range(n_settle):
        _, angles = world.advance(every)
        pos, rpy, feet, body_touching = world.sense()
        _check_finite(pos, rpy, world.steps)
        cause = fall_cause(pos[2], rpy[0], rpy[1], body_touching, limits)
        if cause is not None:
            break
    fall_t = 0.0 if cause is not None else math.nan

    # Run: each control step commands the controller's targets, steps the physics (summing the joints' work),
    # then senses once. A sample pairs the feet with the controller state of the command the motors track.
    samples: list[tuple] = []  # (pos, rpy, feet, stance signal of the applied command, angles, applied targets)
    commanded: list[np.ndarray] = []
    states: list[dict[str, np.ndarray]] = []
    energy = 0.0
    start = (pos, rpy)  # base position and attitude when the controller starts
    no_signal = np.full(4, math.nan)
    world.count_saturation()  # the servos' limits and the board's pace are counted over the run phase
    for k in range(n_run if cause is None else 0):
        t = k * control_dt
        for event in perturb.due(t):
            event(world)
        q = controller.targets(_sensed(t, pos, rpy, feet, angles))
        if trial.fault == "nan" and k == n_run // 2:
            q = np.full_like(q, np.nan)
        if not math.isfinite(float(q.sum())):
            raise FloatingPointError(
                f"non-finite joint targets from controller {spec.controller.name!r} at t={t:.3f} s"
            )
        state = controller.state()
        world.command(q, state)
        work, angles = world.advance(every)
        energy += work
        pos, rpy, feet, body_touching = world.sense()
        _check_finite(pos, rpy, world.steps)
        samples.append((pos, rpy, feet, world.applied_tag.get(STANCE_SIGNAL, no_signal), angles, world.applied_targets))
        if record:
            commanded.append(q)
            states.append(state)
        if observer is not None:
            observer(world, t + control_dt)
        cause = fall_cause(pos[2], rpy[0], rpy[1], body_touching, limits)
        if cause is not None:
            fall_t = t + control_dt
            break

    n = len(samples)
    cols = list(zip(*samples, strict=True)) if n else [()] * 6
    t_arr = (np.arange(n) + 1) * control_dt
    pos_arr = np.array(cols[0], dtype=float).reshape(n, 3)
    rpy_arr = np.array(cols[1], dtype=float).reshape(n, 3)
    feet_arr = np.array(cols[2], dtype=bool).reshape(n, 4)
    signal = np.array(cols[3], dtype=float).reshape(n, 4)
    ang_arr = np.array(cols[4], dtype=float).reshape(n, -1)[:, :8] if n else np.empty((0, 8))
    applied = np.array(cols[5], dtype=float).reshape(n, -1)[:, :8] if n else np.empty((0, 8))
    ep = Episode(
        t=t_arr,
        pos=pos_arr,
        rpy=rpy_arr,
        feet=feet_arr,
        stance_signal=signal,
        start_pos=np.array(start[0]),
        start_yaw=start[1][2],
        energy_j=energy,
    )
    row.update(
        episode_metrics(
            ep, robot.nominal_height_m, world.body_length_m, world.mass_kg, sim.gravity, skip_s=controller.transient_s
        )
    )
    row["tracking_rms_rad"] = float(np.sqrt(np.mean((ang_arr - applied) ** 2))) if n else math.nan
    row.update(world.actuator_metrics())
    fell = cause is not None
    row.update(
        status="fell" if fell else "ok",
        error="",
        fell=fell,
        fall_time_s=fall_t,
        fall_cause=cause or "",
        sim_steps=world.steps,
    )
    if not record:
        return None
    names = states[0].keys() if states else ()
    return Recording(
        t=t_arr,
        pos=pos_arr,
        rpy=rpy_arr,
        feet=feet_arr,
        targets=np.array(commanded, dtype=float).reshape(n, -1)[:, :8],
        angles=ang_arr,
        state={name: np.array([s[name] for s in states], dtype=float) for name in names},
    )


__all__ = ["ROW_COLUMNS", "Observer", "Recording", "empty_row", "run_trial", "simulate"]
