"""``python -m bench.motors [--repeats 5]`` (``make bench`` part ``motors``): what the explicit motor model and the
effort columns cost a trial.

One run, interleaved, the same gait (the paper grid's best cell) and seed: at the PD's physics step
(conf/sim/laikago_pd.yaml) the paper's motor model (``robot/motor=urdf``), the explicit PD (``robot/motor=unitree``)
and the paper's model with the per-step effort log off (what the effort columns cost); at the paper's step, the
paper's model with the log on and off. Each trial is timed in CPU time of this process (the engine runs in it), so
that other jobs on a shared machine move the figures less than wall time would; wall time beside it. Then the
effort log's own calls are timed one by one in the same trials (:func:`account`): the difference of two whole
trials moves by a few per cent on a shared machine, the calls' own time does not. Prints a Markdown table
(docs/results/bench.md, "Motor models").
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Iterator
from contextlib import contextmanager

from sweep.config.compose import compose_config
from sweep.trial.effort import EffortLog
from sweep.trial.episode import simulate
from sweep.trial.spec import trial_spec
from sweep.trial.world import close_worlds, get_world, readings
from sweep.trial.world.drive import Drive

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
ACCOUNTED = {
    "urdf, dt 1/240": GAIT,
    "urdf, dt 1/960": [*GAIT, *FINE],
    "unitree (pd), dt 1/960": [*GAIT, "robot/motor=unitree"],
}
"""The cases whose effort log is also timed call by call (:func:`account`)."""
LOG_CALLS = (
    (EffortLog, "add_joints"),
    (EffortLog, "add_pd"),
    (EffortLog, "add_contacts"),
    (Drive, "_feet_states"),
    (readings, "effort_metrics"),
)
"""Every call the effort columns add to a trial: a physics step's joints, a control step's contacts and feet, the
columns at the end. Not the contact read itself: the control loop reads the contacts at that step anyway, and
takes the log's."""


def _time(overrides: list[str], log: bool) -> tuple[float, float, int]:
    """CPU s, wall s and physics steps of one trial (its world built and warmed first)."""
    spec = trial_spec(compose_config(overrides))
    world = get_world(spec.robot, spec.sim)
    world.log_effort = log
    gc.collect()  # a trial pays for its own garbage, not for a full collection its predecessors left due
    cpu, wall = time.process_time(), time.perf_counter()
    row, _ = simulate(spec, SEED, world=world)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    world.log_effort = True
    if row["status"] == "error":
        raise RuntimeError(row["error"])
    return cpu, wall, int(row["sim_steps"])


@contextmanager
def _timed(calls, spent: list[float]) -> Iterator[None]:
    """While inside, each of ``calls`` ((owner, name)) adds the seconds it takes to ``spent[0]``, less what the
    timing itself adds inside its window (:func:`_timing_overhead`)."""
    originals = [(owner, name, getattr(owner, name)) for owner, name in calls]
    overhead = _timing_overhead()

    def timed(fn):
        def call(*args, **kwargs):
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[0] += time.perf_counter() - t - overhead

        return call

    for owner, name, fn in originals:
        setattr(owner, name, timed(fn))
    try:
        yield
    finally:
        for owner, name, fn in originals:
            setattr(owner, name, fn)


def _timing_overhead(n: int = 100_000) -> float:
    """Seconds a timed call of nothing measures (the clock read and the call's dispatch), median of 5 runs of
    ``n``."""

    def nothing(*args, **kwargs):
        return None

    runs = []
    for _ in range(5):
        spent = 0.0
        for _ in range(n):
            t = time.perf_counter()
            try:
                nothing(1, 2)
            finally:
                spent += time.perf_counter() - t
        runs.append(spent / n)
    return statistics.median(runs)


def account(repeats: int) -> dict[str, list[float]]:
    """Per case of :data:`ACCOUNTED`: the share of each repeat's trial (wall time) spent in the effort columns'
    calls (:data:`LOG_CALLS`). The difference of two whole trials, log on and off, moves by several per cent on a
    shared machine; this sum of the calls themselves does not, though it leaves out what they cost indirectly
    (caches)."""
    shares: dict[str, list[float]] = {name: [] for name in ACCOUNTED}
    for _ in range(repeats):
        for name, overrides in ACCOUNTED.items():
            spec = trial_spec(compose_config(overrides))
            world, spent = get_world(spec.robot, spec.sim), [0.0]
            gc.collect()
            with _timed(LOG_CALLS, spent):
                wall = time.perf_counter()
                simulate(spec, SEED, world=world)
                wall = time.perf_counter() - wall
            shares[name].append(spent[0] / wall)
            close_worlds()
    return shares


def measure(repeats: int) -> dict[str, tuple[list[float], list[float], int]]:
    """Per case: CPU s and wall s of each repeat, physics steps of a trial. Each repeat times every case twice, in
    order and then in reverse (A B ... B A), and keeps the sum: a load that rises or falls over a repeat moves
    each case alike."""
    cpu: dict[str, list[float]] = {name: [] for name in CASES}
    wall: dict[str, list[float]] = {name: [] for name in CASES}
    steps: dict[str, int] = {}
    for overrides in CASES.values():  # numba's cache and the engine warm before the first timing
        _time(overrides, log=True)
        close_worlds()
    order = [*CASES, *reversed(CASES)]
    for _ in range(repeats):
        c_sum = dict.fromkeys(CASES, 0.0)
        w_sum = dict.fromkeys(CASES, 0.0)
        for name in order:
            c, w, steps[name] = _time(CASES[name], log="off" not in name)
            c_sum[name] += c / 2
            w_sum[name] += w / 2
            close_worlds()
        for name in CASES:
            cpu[name].append(c_sum[name])
            wall[name].append(w_sum[name])
    return {name: (cpu[name], wall[name], steps[name]) for name in CASES}


def _paired(a: list[float], b: list[float]) -> float:
    """Median over repeats of a / b, both timed in the same repeat (:func:`measure`)."""
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


def _saved(off: list[float], on: list[float]) -> tuple[float, float, float]:
    """The share of a trial the log costs, 1 - off / on of each repeat: median, first and third quartile."""
    shares = [1 - a / b for a, b in zip(off, on, strict=True)]
    q1, _, q3 = statistics.quantiles(shares, n=4) if len(shares) > 1 else (shares[0],) * 3
    return statistics.median(shares), q1, q3


def markdown(
    runs: dict[str, tuple[list[float], list[float], int]], repeats: int, shares: dict[str, list[float]]
) -> str:
    """The table (medians), the motor model's ratio and the effort columns' share against their targets."""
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
    whole = {dt: _saved(runs[f"urdf, dt {dt}, effort log off"][0], runs[base[dt]][0]) for dt in ("1/240", "1/960")}
    calls = "; ".join(
        f"{name} {100 * statistics.median(v):.1f} % ({100 * min(v):.1f} - {100 * max(v):.1f})"
        for name, v in shares.items()
    )
    lines += [
        "",
        f"- Explicit motor model against the paper's at the same step: {pd:.3f}x (target <= 1.25x).",
        f"- Effort columns, their calls timed one by one (median of {repeats}, min - max): {calls} of a trial "
        "(target <= 5 %).",
        "- Effort columns, whole trials with the log on against off (median, quartiles of the repeats): "
        + "; ".join(f"{100 * m:.1f} % at {dt} s ({100 * lo:.1f} - {100 * hi:.1f})" for dt, (m, lo, hi) in whole.items())
        + ".",
        "",
        "Each table figure is the mean of two trials a repeat, timed in order and in reverse; the ratios are medians",
        "over the repeats of each case against its baseline in the same repeat. The calls timed one by one are the",
        "effort log's entry points (bench.motors.LOG_CALLS), less the timing's own cost, over the trial's wall time.",
    ]
    return "\n".join(lines)


def run(repeats: int) -> str:
    return markdown(measure(repeats), repeats, account(repeats))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench.motors", description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="interleaved repeats of each case (default 5)")
    print(run(ap.parse_args().repeats))
