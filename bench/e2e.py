"""``python -m bench.e2e`` (``make bench ARGS="--part e2e"``): what a user waits for, against bare PyBullet stepping
measured beside it in the same run.

1. Start-up: the one-cell command ``python -m sweep grid=none seeds=1 trial.settle_s=0 trial.duration_s=0.1
   n_jobs=1``, whole (a new process, as typed), in wall time and as the bare Laikago steps the same process makes in
   that time (goal: at most 6,000); beside it the floor of any such command: the interpreter alone and
   ``import sweep.cli``.
2. End to end: ``python -m sweep gait=trot grid=omega seeds=1`` and ``grid=gains`` (324 trials), whole, as physics
   steps a second (the rows' ``sim_steps`` over the command's wall time), against ``n_jobs`` processes of bare
   stepping run at the same time (their steps/s summed), measured just before and just after (goals 0.85 and
   0.9). Where the time goes: the workers' share of the wall time spent in trials (the rows' ``wall_s``), and the
   trials' own steps/s against bare stepping.

Bare stepping is the standing Laikago of ``bench.harness`` (plane, the same dt, all driven joints holding their
targets), timed in wall time here, since the user's wait is wall time.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BARE_STEPS = 6000
ONE_CELL = ["grid=none", "seeds=1", "trial.settle_s=0", "trial.duration_s=0.1", "n_jobs=1", "progress=false"]
GRIDS = {
    "omega": (["gait=trot", "grid=omega", "seeds=1"], 0.85),  # the paper's grid: 36 trials
    "gains": (["gait=trot", "grid=gains", "seeds=1"], 0.9),  # 324 trials
}
STARTUP_GOAL_STEPS = 6000


def bare_wall_rate(steps: int = BARE_STEPS) -> float:
    """Bare stepping of the standing Laikago in this process, steps per wall second (world built first)."""
    from sweep import compose_config, trial_spec
    from sweep.trial.spec import trial_config
    from sweep.trial.world import get_world

    spec = trial_spec(trial_config(compose_config(["mapping.hip_range=0", "mapping.knee_range=0"])))
    world = get_world(spec.robot, spec.sim)
    world.reset()
    world.hold(world.standing_targets())
    world.advance(240)
    t0 = time.perf_counter()
    world.step_only(steps)
    return steps / (time.perf_counter() - t0)


WALKING_CELL = ["grid=none", "cpg.omega_stance=3.5", "cpg.omega_swing=3.0"]
"""A cell of the paper's grid that walks (bench.harness's): the motion the walking baseline replays."""


def replay_rates(overrides: list[str], seed_index: int = 0) -> tuple[float, float]:
    """A trial of the cell ``overrides`` and PyBullet's own pace on its motion, steps per wall second each: the
    trial as the sweep runs it, then the commands it sent (recorded in a second run) replayed open loop, one
    ``setJointMotorControlArray`` and ``sim.control_every`` bare steps a control step, nothing else (no actuator
    model, no readings, no metrics), over settle and run as the trial (to its fall, if it fell)."""
    import numpy as np

    from sweep import compose_config, simulate, trial_spec
    from sweep.config.identity import trial_seed
    from sweep.trial.spec import trial_config
    from sweep.trial.world import get_world

    cfg = trial_config(compose_config(["grid=none", *overrides]))
    spec = trial_spec(cfg)
    world = get_world(spec.robot, spec.sim)
    seed = trial_seed(cfg, seed_index)
    row, _ = simulate(spec, seed, world=world)
    _, rec = simulate(spec, seed, record=True, world=world)
    settle = round(spec.trial.settle_s / spec.control_dt)
    every = spec.sim.control_every
    commands = [np.concatenate((q, world.fixed_angles)) for q in rec.targets]
    world.reset()
    world.hold(rec.targets[0] if len(rec.targets) else world.standing_targets())
    t0 = time.perf_counter()
    world._drive(
        commands[0] if commands else world.standing_targets()
    )  # the motors' targets, as the actuator hands them
    world.step_only(settle * every)
    for q in commands:
        world._drive(q)
        world.step_only(every)
    replay = (settle + len(commands)) * every / (time.perf_counter() - t0)
    return float(row["sim_steps"]) / float(row["wall_s"]), replay


def bare_walking_rate() -> float:
    """PyBullet's own pace on a walking trial: :func:`replay_rates` of WALKING_CELL, the replay's."""
    return replay_rates(WALKING_CELL[1:])[1]


SAMPLED_CELLS = 8
"""Cells of a grid whose trials are each run against the bare replay of their own motion (:func:`own_replays`)."""


def own_replays(grid: str, n: int = SAMPLED_CELLS) -> dict:
    """``n`` cells spread over ``grid``, each trial against the bare replay of its own commands (one process):
    the median of trial / replay (the harness's own share of a trial, whatever the motion) and the replays'
    rates against WALKING_CELL's (how much PyBullet's step costs move across the grid's motions)."""
    from sweep import compose_config
    from sweep.run.grid_run import plan_sweep

    args, _ = GRIDS[grid]
    cells = plan_sweep(compose_config([*args, "seeds=1"])).cells
    picked = [cells[round(i * (len(cells) - 1) / max(1, n - 1))] for i in range(min(n, len(cells)))]
    walking = replay_rates(WALKING_CELL[1:])[1]
    fixed = [a for a in args if not a.startswith(("grid=", "seeds="))]
    pairs = [replay_rates([*fixed, *(f"{k}={v}" for k, v in c.values.items())]) for c in picked]
    shares = [trial / replay for trial, replay in pairs]
    costs = [walking / replay for _, replay in pairs]  # a step of this motion over a step of the walking cell's
    return {
        "cells": len(picked),
        "trial_over_own_replay": statistics.median(shares),
        "trial_over_own_replay_range": (min(shares), max(shares)),
        "step_cost_vs_walking_cell": (min(costs), statistics.median(costs), max(costs)),
    }


def _bare_proc(kind: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "bench.e2e", f"--bare={kind}"], stdout=subprocess.PIPE, text=True)


def parallel_bare(n: int, kind: str = "standing") -> float:
    """``n`` processes stepping at once (``kind``: standing, or walking), their steps per wall second, summed."""
    procs = [_bare_proc(kind) for _ in range(n)]
    return sum(float(p.communicate()[0].strip().splitlines()[-1]) for p in procs)


def one_bare() -> float:
    return parallel_bare(1)


def wall_of(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, timeout=3600)
    return time.perf_counter() - t0


def sweep_cmd(args: list[str], run: Path) -> list[str]:
    return [sys.executable, "-m", "sweep", *args, "progress=false", f"hydra.run.dir={run}"]


def startup(root: Path, repeats: int) -> dict:
    """Figure 1: the one-cell command, the interpreter and ``import sweep.cli``, each with bare stepping beside."""
    out: dict[str, list[float]] = {"command_s": [], "python_s": [], "import_s": [], "bare": []}
    for i in range(repeats):
        before = one_bare()
        out["python_s"].append(wall_of([sys.executable, "-c", "pass"]))
        out["import_s"].append(wall_of([sys.executable, "-c", "import sweep.cli"]))
        out["command_s"].append(wall_of(sweep_cmd(ONE_CELL, root / f"one-{i}")))
        out["bare"].append((before + one_bare()) / 2)
    return out


def end_to_end(root: Path, grid: str, n_jobs: int) -> dict:
    """Figure 2 for one grid: the whole command against ``n_jobs`` bare processes before and after."""
    import pandas as pd

    args, goal = GRIDS[grid]
    run = root / f"grid-{grid}"
    before, walking_before = parallel_bare(n_jobs), parallel_bare(n_jobs, "walking")
    wall = wall_of(sweep_cmd([*args, f"n_jobs={n_jobs}"], run))
    after, walking_after = parallel_bare(n_jobs), parallel_bare(n_jobs, "walking")
    df = pd.read_parquet(run / "results")
    steps = int(df["sim_steps"].sum())
    bare = (before + after) / 2
    return {
        "grid": grid,
        "trials": len(df),
        "wall_s": wall,
        "steps": steps,
        "steps_per_s": steps / wall,
        "bare_parallel": bare,
        "bare_before": before,
        "bare_after": after,
        "ratio": steps / wall / bare,
        "walking_parallel": (walking_before + walking_after) / 2,
        "walking_ratio": steps / wall / ((walking_before + walking_after) / 2),
        "goal": goal,
        "busy_share": float(df["wall_s"].sum()) / (n_jobs * wall),
        "in_trial_ratio": steps / float(df["wall_s"].sum()) / (bare / n_jobs),
        **own_replays(grid),
    }


def markdown(start: dict, grids: list[dict], n_jobs: int) -> str:
    med = {k: statistics.median(v) for k, v in start.items()}
    lines = [
        "| figure | wall | bare steps/s beside | in bare steps | goal |",
        "|---|---|---|---|---|",
    ]
    for name, key in (
        ("the interpreter alone (`python -c pass`)", "python_s"),
        ("`python -c 'import sweep.cli'`", "import_s"),
        ("one-cell command, whole (`" + " ".join(["python -m sweep", *ONE_CELL[:-1]]) + "`)", "command_s"),
    ):
        steps = med[key] * med["bare"]
        goal = ""
        if key == "command_s":
            goal = f"<= {STARTUP_GOAL_STEPS:,} ({'met' if steps <= STARTUP_GOAL_STEPS else 'missed'})"
        spread = f" ({min(start[key]):.2f} – {max(start[key]):.2f})" if len(start[key]) > 1 else ""
        lines.append(f"| {name} | {med[key]:.2f} s{spread} | {med['bare']:.0f} | {steps:,.0f} | {goal} |")
    lines += [
        "",
        f"| grid (n_jobs={n_jobs}) | trials | wall | steps/s end to end | {n_jobs} x bare standing, beside (before – "
        "after) | ratio | goal | {n} x bare walking replay | ratio to it | workers busy in trials | trials' own "
        "steps/s / bare standing | a trial / the bare replay of its own motion, median of {c} cells (min – max) | "
        "a step of their motions / a step of the walking cell's (min, median, max) |".replace(
            "{n}", str(n_jobs)
        ).replace("{c}", str(SAMPLED_CELLS)),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for g in grids:
        met = "met" if g["ratio"] >= g["goal"] else "missed"
        walk = "met" if g["walking_ratio"] >= g["goal"] else "missed"
        lines.append(
            f"| {g['grid']} | {g['trials']} | {g['wall_s']:.1f} s | {g['steps_per_s']:.0f} | {g['bare_parallel']:.0f} "
            f"({g['bare_before']:.0f} – {g['bare_after']:.0f}) | {g['ratio']:.3f} | >= {g['goal']} ({met}) | "
            f"{g['walking_parallel']:.0f} | {g['walking_ratio']:.3f} ({walk}) | {g['busy_share']:.3f} | "
            f"{g['in_trial_ratio']:.3f} | {g['trial_over_own_replay']:.3f} ({g['trial_over_own_replay_range'][0]:.3f} "
            f"– {g['trial_over_own_replay_range'][1]:.3f}) | "
            + ", ".join(f"{c:.2f}" for c in g["step_cost_vs_walking_cell"])
            + " |"
        )
    return "\n".join(lines) + "\n"


def run(repeats: int = 3, grids: tuple[str, ...] = ("omega", "gains"), n_jobs: int | None = None) -> tuple[dict, str]:
    import shutil

    n = n_jobs or os.cpu_count() or 1
    root = Path(tempfile.mkdtemp(prefix="cpg-e2e-"))
    try:
        start = startup(root, repeats)
        results = [end_to_end(root, g, n) for g in grids]
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return {"startup": start, "grids": results}, markdown(start, results, n)


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m bench.e2e", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the start-up figures (default 3)")
    ap.add_argument("--grids", default="omega,gains", help="grids of figure 2 (default omega,gains; '' for none)")
    ap.add_argument("--bare", choices=("standing", "walking"), default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.bare:
        print(bare_wall_rate() if args.bare == "standing" else bare_walking_rate())
        return 0
    res, text = run(args.repeats, tuple(g for g in args.grids.split(",") if g))
    print(json.dumps(res, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
