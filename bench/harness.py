"""How close the harness runs to PyBullet's own speed, and how it scales. Each figure is a ratio within one run.

Measures (each repeated, median and spread reported):
1. bare ``stepSimulation`` of the Laikago world (plane, same dt, all driven joints holding constant targets);
2. ``run_trial`` physics steps per second on the same standing world (zero CPG amplitude: the CPG, control,
   fall checks and metrics all run, the physics is the same as in 1), as a ratio to 1; and, for a walking
   trial, the share of its wall time spent inside ``stepSimulation``;
3. fixed cost per trial: world build (connect + load, once per worker), reset + settle, config check + row;
4. parallel efficiency of the paper's grid (``grid=omega seeds=1``) at n_jobs=1 and n_jobs=all cores;
5. that grid's wall time and the simulated time saved by stopping at falls (also on a fall-heavy variant);
6. the CPG alone: compiled oscillator steps per second, and the plain-numpy step for comparison.
Single-process figures are timed in process CPU time; the grids (4, 5) in wall time, as the user waits for them.
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import shutil
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import cpg
from sweep import compose_config, run_trial, trial_spec
from sweep.cli import run_sweep
from sweep.trial.model import ENGINE_VERSION
from sweep.trial.spec import trial_config
from sweep.trial.world import World, close_worlds, get_world

WALKING = ["cpg.omega_stance=3.5", "cpg.omega_swing=3.0"]
STANDING = ["mapping.hip_range=0", "mapping.knee_range=0"]
FALL_HEAVY = ["robot.motor.time_constant_s=0.041666666666666664"]  # PyBullet's default kp 0.1: most cells fall


@dataclass
class Figure:
    name: str
    values: list[float] = field(default_factory=list)
    unit: str = ""
    target: str = ""

    @property
    def median(self) -> float:
        return statistics.median(self.values)

    def spread(self) -> str:
        return f"{min(self.values):.4g} – {max(self.values):.4g}" if len(self.values) > 1 else ""


def _clock() -> float:
    """This process's CPU time, s: single-process figures do not count time the scheduler gave other processes.
    It still varies with the host's load (frequency, caches, stolen time): hence the spreads."""
    return time.process_time()


def _timed(fn: Callable[[], object]) -> tuple[float, object]:
    t0 = _clock()
    out = fn()
    return _clock() - t0, out


def bare_steps_per_s(world: World, steps: int) -> float:
    world.reset()
    world.hold(world.standing_targets())
    world.advance(240)  # settle, as a trial does, so both measure a standing robot
    t0 = _clock()
    world.step_only(steps)
    return steps / (_clock() - t0)


def physics_share(cfg: dict, seed: int) -> float:
    """Share of a trial's wall time spent inside stepSimulation (the rest is the harness)."""
    from sweep.trial.world import pb

    inside = [0.0]
    original = pb.stepSimulation

    def timed_step(**kwargs) -> None:
        t0 = _clock()
        original(**kwargs)
        inside[0] += _clock() - t0

    pb.stepSimulation = timed_step
    try:
        wall, _ = _timed(lambda: run_trial(cfg, seed))
    finally:
        pb.stepSimulation = original
    return inside[0] / wall


BITTLE_WALKING = ["robot=bittle", "controller=skill"]
"""Petoi's trot on the Bittle model through its BiBoard: the trial whose firmware and servo model is timed."""


def actuator_share(cfg: dict, seed: int) -> float:
    """Share of a Bittle trial's wall time spent in the firmware and servo model: the board's passes and the
    latency (``Actuator.due``) and handing targets to the engine's servo (``World._drive``). Not timed: the servo's
    own physics (inside stepSimulation) and the saturation count in ``World.advance`` (8 comparisons a step)."""
    from sweep.trial.actuator import Actuator
    from sweep.trial.world import World

    inside = [0.0]
    originals = (Actuator.due, World._drive)

    def timed(fn):
        def wrapper(*args, **kwargs):
            t0 = _clock()
            out = fn(*args, **kwargs)
            inside[0] += _clock() - t0
            return out

        return wrapper

    Actuator.due, World._drive = timed(Actuator.due), timed(World._drive)
    try:
        wall, _ = _timed(lambda: run_trial(cfg, seed))
    finally:
        Actuator.due, World._drive = originals
    return inside[0] / wall


def cpg_steps_per_s(network, steps: int = 3000) -> tuple[float, float]:
    """(compiled RK4 steps/s, plain-numpy RK4 steps/s) for a network spec (:class:`sweep.trial.controllers.CpgSpec`)."""
    net = cpg.HopfNetwork(network.hopf, network.coupling)
    x, y = cpg.initial_state(0)
    net.advance(x, y, 1 / 300, 1)
    wall, _ = _timed(lambda: [net.advance(x, y, 1 / 300, 5) for _ in range(steps // 5)])
    compiled = steps / wall

    def numpy_rk4(x: np.ndarray, y: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        k1 = net.derivative(x, y)
        k2 = net.derivative(x + h / 2 * k1[0], y + h / 2 * k1[1])
        k3 = net.derivative(x + h / 2 * k2[0], y + h / 2 * k2[1])
        k4 = net.derivative(x + h * k3[0], y + h * k3[1])
        return (
            x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            y + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
        )

    n = steps // 10
    wall, _ = _timed(lambda: [numpy_rk4(x, y, 1 / 300) for _ in range(n)])
    return compiled, n / wall


def sweep_once(overrides: list[str], n_jobs: int, root: Path) -> dict:
    cfg = compose_config(["grid=omega", "seeds=1", "progress=false", f"n_jobs={n_jobs}", *overrides])
    run = Path(tempfile.mkdtemp(dir=root))
    return run_sweep(cfg, run)


@dataclass
class _Trials:
    """The resolved trial configs that the single-process figures time."""

    walking: dict
    standing: dict
    short: dict  # standing, one control step long: the fixed cost of a trial
    bittle: dict

    @classmethod
    def compose(cls, quick: bool) -> _Trials:
        walking = trial_config(compose_config(WALKING))
        standing = trial_config(compose_config(STANDING))
        bittle = trial_config(compose_config(BITTLE_WALKING))
        if quick:
            for c in (walking, standing, bittle):
                c["trial"]["duration_s"] = 0.5
        control_dt = trial_spec(standing).control_dt
        short = {**standing, "trial": {**standing["trial"], "duration_s": control_dt}}
        return cls(walking, standing, short, bittle)


def _trial_figures() -> dict[str, Figure]:
    """The figures measured in this process (1, 2, 3, 6, 7), by key."""
    return {
        "bare": Figure("1. bare stepSimulation, standing Laikago", unit="steps/s"),
        "trial": Figure("2. run_trial, same standing world", unit="steps/s"),
        "ratio": Figure("2. run_trial / bare stepping (same world)", unit="ratio", target=">= 0.9"),
        "share": Figure("2. walking trial: share of wall time inside stepSimulation", unit="ratio", target=">= 0.9"),
        "load": Figure("3. world build: connect + load plane and URDF (once per worker)", unit="s"),
        "fixed": Figure("3. per-trial fixed cost: config check, reset, settle, metrics, row", unit="s"),
        "fixed_share": Figure("3. per-trial fixed cost as a share of a 10 s trial", unit="ratio"),
        "cpg": Figure("6. CPG alone, compiled RK4", unit="steps/s"),
        "cpg_numpy": Figure("6. CPG alone, plain numpy RK4 (for comparison)", unit="steps/s"),
        "cpg_share": Figure("6. CPG cost per physics step, as a share of one bare step", unit="ratio"),
        "actuator": Figure(
            "7. Bittle trial (trF, BiBoard): share in the firmware + servo model", unit="ratio", target="<= 0.15"
        ),
    }


def _measure_trials(figs: dict[str, Figure], trials: _Trials, steps: int) -> None:
    """One repeat of the single-process figures, appended to ``figs``; ``steps``: bare physics steps timed."""
    spec = trial_spec(trials.standing)
    close_worlds()
    load, world = _timed(lambda: get_world(spec.robot, spec.sim))
    figs["load"].values.append(load)
    before = bare_steps_per_s(world, steps)
    wall, row = _timed(lambda: run_trial(trials.standing, 1))
    after = bare_steps_per_s(get_world(spec.robot, spec.sim), steps)
    bare = (before + after) / 2  # bracket the trial: the machine's speed drifts
    figs["bare"].values.append(bare)
    figs["trial"].values.append(row["sim_steps"] / wall)
    figs["ratio"].values.append(row["sim_steps"] / wall / bare)
    figs["share"].values.append(physics_share(trials.walking, 1))
    fixed, _ = _timed(lambda: run_trial(trials.short, 1))
    figs["fixed"].values.append(fixed)
    full, _ = _timed(lambda: run_trial(trials.walking, 1))
    figs["fixed_share"].values.append(fixed / full)
    compiled, plain = cpg_steps_per_s(spec.controller.spec, steps)
    figs["cpg"].values.append(compiled)
    figs["cpg_numpy"].values.append(plain)
    cpg_per_step = (1 / compiled) * (spec.sim.dt / spec.controller.spec.cpg_dt)  # CPG steps per physics step
    figs["cpg_share"].values.append(cpg_per_step * bare)
    figs["actuator"].values.append(actuator_share(trials.bittle, 1))


def _measure_grids(repeats: int, spec, cores: int) -> tuple[dict[str, Figure], dict]:
    """Figures 4 and 5: the paper's grid at n_jobs=1 and all cores, and a fall-heavy variant; the falls seen."""
    trial_steps = round((spec.trial.settle_s + spec.trial.duration_s) / spec.sim.dt)
    full_steps = 36 * trial_steps
    # outside outputs/: a benchmark's sweeps must not move outputs/latest away from the user's last run
    root = Path(tempfile.mkdtemp(prefix="cpg-bench-"))
    one, all_, heavy = (
        Figure("4. grid=omega seeds=1, n_jobs=1", unit="s"),
        Figure(f"4. grid=omega seeds=1, n_jobs={cores}", unit="s"),
        Figure("5. fall-heavy grid (kp 0.1), n_jobs=all", unit="s"),
    )
    speedup = Figure(f"4. speed-up over {cores} cores / {cores}", unit="ratio", target=">= 0.85")
    saved, saved_heavy = (
        Figure("5. simulated time saved by stopping at falls", unit="share"),
        Figure("5. ... on the fall-heavy grid", unit="share"),
    )
    scaling = {}
    for _ in range(repeats):
        s1 = sweep_once([], 1, root)
        sn = sweep_once([], -1, root)
        sh = sweep_once(FALL_HEAVY, -1, root)
        one.values.append(s1["wall_s"])
        all_.values.append(sn["wall_s"])
        heavy.values.append(sh["wall_s"])
        speedup.values.append(s1["wall_s"] / sn["wall_s"] / cores)
        saved.values.append(1 - sn["simulated_s"] / (full_steps * spec.sim.dt))
        saved_heavy.values.append(1 - sh["simulated_s"] / (full_steps * spec.sim.dt))
        scaling = {"falls": sn["falls"], "falls_heavy": sh["falls"]}
    shutil.rmtree(root, ignore_errors=True)
    figs = {"one": one, "all": all_, "speedup": speedup, "heavy": heavy, "saved": saved, "saved_heavy": saved_heavy}
    return figs, scaling


def run(repeats: int = 3, quick: bool = False) -> tuple[list[Figure], dict]:
    """Measure everything; ``quick`` shrinks the work (a smoke test of the benchmark, not a measurement)."""
    trials = _Trials.compose(quick)
    figs = _trial_figures()
    run_trial(trials.walking, 1)  # compile and load once
    for _ in range(repeats):
        _measure_trials(figs, trials, steps=300 if quick else 3000)
    scaling = {}
    if not quick:
        grid_figs, scaling = _measure_grids(repeats, trial_spec(trials.standing), os.cpu_count() or 1)
        figs.update(grid_figs)
    return list(figs.values()), scaling


def machine() -> dict[str, str]:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from importlib.metadata import version

    versions = {p: version(p) for p in ("numpy", "numba", "joblib", "pandas", "hydra-core")}
    return {
        "engine": ENGINE_VERSION,
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "python": platform.python_version(),
        **versions,
        "date": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
    }


def markdown(figures: list[Figure], info: dict[str, str], notes: dict, repeats: int) -> str:
    head = ", ".join(f"{k} {v}" for k, v in info.items())
    lines = [
        f"Machine: {head}. Each figure: median of {repeats} repeats (spread = min – max).",
        "",
        "| figure | median | spread | unit | target |",
        "|---|---|---|---|---|",
    ]
    for f in figures:
        met = ""
        if f.target:
            op, bound = f.target.split()
            ok = f.median <= float(bound) if op == "<=" else f.median >= float(bound)
            met = f"{f.target} ({'met' if ok else 'missed'})"
        lines.append(f"| {f.name} | {f.median:.4g} | {f.spread()} | {f.unit} | {met} |")
    if notes:
        lines.append("")
        lines.append(
            f"Falls in the paper's grid: {notes['falls']} of 36 (default gains), {notes['falls_heavy']} of 36 (kp 0.1)."
        )
    return "\n".join(lines) + "\n"
