"""One trial: the CPG walking a robot in PyBullet, headless, from spawn to fall or time-out, as a row of metrics.

A trial is a function of its resolved config and seed. Phases: spawn in the standing pose, settle for
``trial.settle_s`` with the CPG held at its initial state, then run the CPG for ``trial.duration_s``. Each control
step (``sim.control_every`` physics steps) commands all driven joints at once, then steps the physics, then reads
the base pose and foot contacts once (fall checks and metrics need no more), then advances the CPG by its own
fixed steps. The seed sets the oscillators' initial state and nothing else.
"""

from __future__ import annotations

import math
import os
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import cpg

from .config import ConfigError, TrialSpec, steps_per, trial_spec
from .falls import FallLimits, fall_cause
from .metrics import GAIT_SKIP_S, METRIC_COLUMNS, Episode, episode_metrics
from .robot import quantize
from .sim import World, close_worlds, get_world

ROW_COLUMNS = (
    "status",
    "error",
    "fell",
    "fall_time_s",
    "fall_cause",
    *METRIC_COLUMNS,
    "sim_steps",
    "wall_s",
    "body_length_m",
    "mass_kg",
)
"""Columns of the row a trial returns (the sweep adds keys, config columns and provenance)."""

Observer = Callable[[World, float], None]
"""Called after every control step of the CPG phase with the world and the time since the CPG started (s)."""


@dataclass
class Recording:
    """Time series of the CPG phase, one row per control step (``trial.record: true``)."""

    t: np.ndarray  # (n,) s since the CPG started
    pos: np.ndarray  # (n, 3) m
    rpy: np.ndarray  # (n, 3) rad
    feet: np.ndarray  # (n, 4) bool
    targets: np.ndarray  # (n, 8) commanded hip (4) then knee (4) angles, URDF space, rad
    angles: np.ndarray  # (n, 8) measured hip then knee angles, rad
    cpg_x: np.ndarray  # (n, 4) oscillator states
    cpg_y: np.ndarray  # (n, 4)


def _check_finite(pos: tuple, rpy: tuple, steps: int) -> None:
    if not math.isfinite(sum(pos) + sum(rpy)):
        raise FloatingPointError(f"non-finite base state at step {steps}: pos={pos}, rpy={rpy}")


def empty_row() -> dict[str, object]:
    row: dict[str, object] = dict.fromkeys(ROW_COLUMNS, math.nan)
    row.update(status="error", error="", fell=False, fall_cause="", sim_steps=0, wall_s=0.0)
    return row


def run_trial(cfg, seed: int) -> dict[str, object]:
    """Run one trial of a resolved config (DictConfig or plain dict) with ``seed``; return its row of metrics.

    A bad config raises ConfigError before any step. Anything that goes wrong while stepping (including
    non-finite state) returns a row with ``status = "error"`` and the error text.
    """
    spec = trial_spec(cfg)
    row, _ = simulate(spec, seed)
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


def _episode(
    spec: TrialSpec, seed: int, world: World, row: dict, observer: Observer | None, record: bool
) -> Recording | None:
    sim, robot, trial = spec.sim, spec.robot, spec.trial
    if trial.fault == "raise":
        raise RuntimeError("fault injected by trial.fault=raise")
    if trial.fault == "exit":
        os._exit(70)  # simulates a trial that kills its worker process
    net = cpg.HopfNetwork(spec.hopf, spec.coupling, spec.integrator)
    x, y = cpg.initial_state(seed, spec.init_scale)
    n_settle = round(trial.settle_s / spec.control_dt)
    n_run = round(trial.duration_s / spec.control_dt)
    every = sim.control_every
    control_dt = spec.control_dt
    cpg_dt, n_cpg = spec.cpg_dt, spec.cpg_steps_per_control
    mapping = spec.mapping
    resolution = robot.motor.resolution_rad
    latency = (
        steps_per("robot.motor.latency_s", robot.motor.latency_s, "sim.dt", sim.dt) if robot.motor.latency_s else 0
    )
    limits = FallLimits(
        h_min_m=sim.fall.h_min_frac * robot.nominal_height_m,
        roll_max_rad=sim.fall.roll_max_rad,
        pitch_max_rad=sim.fall.pitch_max_rad,
        body_contact=sim.fall.body_contact,
    )

    def targets_at(x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        hip, knee = cpg.joint_angles(*net.outputs(x, y, t), mapping)
        return quantize(world.urdf_targets(hip, knee), resolution)

    world.reset(tuple(trial.spawn_rpy))
    q_applied = targets_at(x, y, 0.0)  # the targets the motors hold now
    world.command(q_applied)

    # Settle: the CPG held at rest at its initial state; a robot that falls here fell at t = 0.
    steps = 0
    cause = None
    for _ in range(n_settle):
        world.step_n(every)
        steps += every
        pos, rpy = world.pose()
        feet, body_touching = world.contacts()
        _check_finite(pos, rpy, steps)
        cause = fall_cause(pos[2], rpy[0], rpy[1], body_touching, limits)
        if cause is not None:
            break
    fall_t = 0.0 if cause is not None else math.nan

    # Run: each control step commands the CPG's targets, steps the physics (summing the joints' work), then
    # samples once. A sample pairs the feet with the oscillator state of the command the motors were tracking.
    samples: list[tuple] = []  # (pos, rpy, feet, y of the applied command, measured angles, applied targets)
    commanded: list[np.ndarray] = []
    cxs: list[np.ndarray] = []
    pending: list[tuple[int, np.ndarray, np.ndarray]] = []  # commands in flight (latency): (due step, q, y)
    y_applied = y
    energy = 0.0
    start_pos = world.pose()  # (position, rpy) when the CPG starts
    for k in range(n_run if cause is None else 0):
        t = k * control_dt
        q = targets_at(x, y, t)
        if latency:
            pending.append((steps + latency, q, y))
            for _ in range(every):
                if pending[0][0] <= steps:
                    _, q_applied, y_applied = pending.pop(0)
                    world.command(q_applied)
                work, angles = world.step_n_work(1)
                energy += work
                steps += 1
        else:
            q_applied, y_applied = q, y
            world.command(q)
            work, angles = world.step_n_work(every)
            energy += work
            steps += every
        pos, rpy = world.pose()
        feet, body_touching = world.contacts()
        _check_finite(pos, rpy, steps)
        samples.append((pos, rpy, feet, y_applied, angles, q_applied))
        if record:
            commanded.append(q)
            cxs.append(x)
        if observer is not None:
            observer(world, t + control_dt)
        x, y = net.advance(x, y, cpg_dt, n_cpg)
        if trial.fault == "nan" and k == n_run // 2:
            x = np.full(4, np.nan)
        if not math.isfinite(float(x @ y)):  # NaN or inf anywhere in the state reaches the product
            raise FloatingPointError(f"non-finite CPG state at t={t + control_dt:.3f} s")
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
    cy_arr = np.array(cols[3], dtype=float).reshape(n, 4)
    ang_arr = np.array(cols[4], dtype=float).reshape(n, -1)[:, :8] if n else np.empty((0, 8))
    applied = np.array(cols[5], dtype=float).reshape(n, -1)[:, :8] if n else np.empty((0, 8))
    ep = Episode(
        t=t_arr,
        pos=pos_arr,
        rpy=rpy_arr,
        feet=feet_arr,
        cpg_y=cy_arr,
        start_pos=np.array(start_pos[0]),
        start_yaw=start_pos[1][2],
        energy_j=energy,
    )
    skip = max(GAIT_SKIP_S, spec.hopf.ramp_s)  # gait statistics once the oscillators (and any ramp) settled
    row.update(
        episode_metrics(ep, robot.nominal_height_m, world.body_length_m, world.mass_kg, sim.gravity, skip_s=skip)
    )
    row["tracking_rms_rad"] = float(np.sqrt(np.mean((ang_arr - applied) ** 2))) if n else math.nan
    fell = cause is not None
    row.update(
        status="fell" if fell else "ok",
        error="",
        fell=fell,
        fall_time_s=fall_t,
        fall_cause=cause or "",
        sim_steps=steps,
    )
    if not record:
        return None
    return Recording(
        t=t_arr,
        pos=pos_arr,
        rpy=rpy_arr,
        feet=feet_arr,
        targets=np.array(commanded, dtype=float).reshape(n, -1)[:, :8],
        angles=ang_arr,
        cpg_x=np.array(cxs, dtype=float).reshape(n, 4),
        cpg_y=cy_arr,
    )


__all__ = ["ROW_COLUMNS", "ConfigError", "Recording", "empty_row", "run_trial", "simulate"]
