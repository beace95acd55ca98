"""``python -m bench.motors [--repeats 3]``: what the explicit motor model and the effort columns cost a trial.

One run, interleaved, the same gait (the paper grid's best cell) and seed, at the same physics step (the PD's,
conf/sim/laikago_pd.yaml): the paper's motor model (``robot/motor=urdf``), the explicit PD
(``robot/motor=unitree``), and the paper's model with the per-step effort log off (what the effort columns cost).
Prints a Markdown table (docs/results/bench.md, "Motor models").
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
    "urdf": [*GAIT, *FINE],
    "unitree": [*GAIT, "robot/motor=unitree"],
    "urdf, effort log off": [*GAIT, *FINE],
}
SEED = 1


def _time(overrides: list[str], log: bool) -> tuple[float, int]:
    spec = trial_spec(compose_config(overrides))
    world = get_world(spec.robot, spec.sim)
    world.log_effort = log
    t = time.perf_counter()
    row, _ = simulate(spec, SEED, world=world)
    wall = time.perf_counter() - t
    world.log_effort = True
    if row["status"] == "error":
        raise RuntimeError(row["error"])
    return wall, int(row["sim_steps"])


def run(repeats: int) -> str:
    walls: dict[str, list[float]] = {name: [] for name in CASES}
    steps: dict[str, int] = {}
    for _ in range(repeats):
        for name, overrides in CASES.items():
            wall, n = _time(overrides, log="off" not in name)
            walls[name].append(wall)
            steps[name] = n
            close_worlds()
    med = {name: statistics.median(v) for name, v in walls.items()}
    lines = [
        "| motor model | median s per trial | physics steps | µs per step | vs urdf |",
        "|---|---|---|---|---|",
    ]
    for name in CASES:
        us = 1e6 * med[name] / steps[name]
        lines.append(f"| {name} | {med[name]:.3f} | {steps[name]} | {us:.0f} | {med[name] / med['urdf']:.3f} |")
    share = (med["urdf"] - med["urdf, effort log off"]) / med["urdf"]
    lines += ["", f"Effort columns (log and metrics): {100 * share:.1f} % of a trial on the paper's model."]
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench.motors", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats of each case (default 3)")
    print(run(ap.parse_args().repeats))
