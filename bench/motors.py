"""``python -m bench.motors [--repeats 5]`` (``make bench`` part ``motors``): what the explicit motor model and the
effort columns cost a trial.

One run, interleaved, the same gait (the paper grid's best cell) and seed: at the PD's physics step
(conf/sim/laikago_pd.yaml) the paper's motor model (``robot/motor=urdf``), the explicit PD (``robot/motor=unitree``)
and the paper's model with the per-step effort log off (what the effort columns cost); at the paper's step, the
paper's model with the log on and off. Each trial is timed in CPU time of this process (the engine runs in it), so
that other jobs on a shared machine move the figures less than wall time would; wall time beside it. Prints a
Markdown table (docs/results/bench.md, "Motor models").
"""

from __future__ import annotations

import argparse
import statistics
import time

from sweep.config.compose import compose_config
from sweep.trial.episode import simulate
from sweep.trial.spec import trial_spec
from sweep.trial.world import close_worlds, get_world

GAIT = ["grid=none", "cpg.omega_stance=3.5", "cpg.omega_swing=4.5"]
FINE = ["sim=laikago_pd"]
CASES = {
    "urdf, dt 1/960": [*GAIT, *FINE],
    "unitree (pd), dt 1/960": [*GAIT, "robot/motor=unitree"],
    "urdf, dt 1/960, effort log off": [*GAIT, *FINE],
    "urdf, dt 1/240 (the paper's run)": GAIT,
    "urdf, dt 1/240, effort log off": GAIT,
}
SEED = 1


def _time(overrides: list[str], log: bool) -> tuple[float, float, int]:
    """CPU s, wall s and physics steps of one trial (its world built and warmed first)."""
    spec = trial_spec(compose_config(overrides))
    world = get_world(spec.robot, spec.sim)
    world.log_effort = log
    cpu, wall = time.process_time(), time.perf_counter()
    row, _ = simulate(spec, SEED, world=world)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    world.log_effort = True
    if row["status"] == "error":
        raise RuntimeError(row["error"])
    return cpu, wall, int(row["sim_steps"])


def measure(repeats: int) -> dict[str, tuple[list[float], list[float], int]]:
    """Per case: CPU s and wall s of each repeat, physics steps of a trial, the cases interleaved ``repeats``
    times."""
    cpu: dict[str, list[float]] = {name: [] for name in CASES}
    wall: dict[str, list[float]] = {name: [] for name in CASES}
    steps: dict[str, int] = {}
    for overrides in CASES.values():  # numba's cache and the engine warm before the first timing
        _time(overrides, log=True)
        close_worlds()
    for _ in range(repeats):
        for name, overrides in CASES.items():
            c, w, steps[name] = _time(overrides, log="off" not in name)
            cpu[name].append(c)
            wall[name].append(w)
            close_worlds()
    return {name: (cpu[name], wall[name], steps[name]) for name in CASES}


def _paired(a: list[float], b: list[float]) -> float:
    """Median over repeats of a / b, each pair timed one after the other: a load that changes between repeats
    moves both."""
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


def markdown(runs: dict[str, tuple[list[float], list[float], int]], repeats: int) -> str:
    """The table (medians), the two ratios against their targets (medians of the ratios of adjacent trials)."""
    lines = [
        f"| case | CPU s per trial (median of {repeats}) | wall s | physics steps | µs CPU a step | vs urdf, same dt |",
        "|---|---|---|---|---|---|",
    ]
    med = {name: (statistics.median(c), statistics.median(w), n) for name, (c, w, n) in runs.items()}
    base = {"1/960": "urdf, dt 1/960", "1/240": "urdf, dt 1/240 (the paper's run)"}
    for name, (cpu, wall, n) in med.items():
        ratio = _paired(runs[name][0], runs[base["1/960" if "1/960" in name else "1/240"]][0])
        lines.append(f"| {name} | {cpu:.3f} | {wall:.3f} | {n} | {1e6 * cpu / n:.0f} | {ratio:.3f} |")
    pd = _paired(runs["unitree (pd), dt 1/960"][0], runs[base["1/960"]][0])
    fine = 1 - _paired(runs["urdf, dt 1/960, effort log off"][0], runs[base["1/960"]][0])
    coarse = 1 - _paired(runs["urdf, dt 1/240, effort log off"][0], runs[base["1/240"]][0])
    lines += [
        "",
        f"- Explicit motor model against the paper's at the same step: {pd:.2f}x (target <= 1.25x).",
        f"- Effort columns (per-step log and metrics): {100 * coarse:.1f} % of a trial at 1/240 s, "
        f"{100 * fine:.1f} % at 1/960 s (target <= 5 %).",
        "",
        "The ratios are medians over the repeats of each case against its baseline timed just before it.",
    ]
    return "\n".join(lines)


def run(repeats: int) -> str:
    return markdown(measure(repeats), repeats)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench.motors", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="interleaved repeats of each case (default 5)")
    print(run(ap.parse_args().repeats))
