"""``python -m bench.scale`` (``make bench ARGS="--part scale"``): a run of 10^5 trials, written and read through
the store's own path.

A synthetic run of a 100 x 100 grid (``cpg.omega_stance`` x ``cpg.omega_swing``) with 10 seeds: its trials are
planned as a sweep plans them (cells checked, keys and seeds derived) and each gets the row of one real short
trial with its metrics varied, stored one part file a trial through :class:`sweep.run.store.ResultStore`, as
the sweep's session stores them. Then, each phase in a fresh process (its own time and peak memory):
- the resume's planning: everything ``python -m sweep ... resume=<run>`` does before its first trial (config and
  cells checked, trial keys, the store opened, damaged files looked for, the trials already done read);
- the final compaction of the store into ``results.parquet``;
- ``python -m analysis.best`` and ``python -m analysis.heatmap`` on the compacted run.
Reported: disk used, files, the most files in one directory, and each phase's time, as a count of bare Laikago
steps measured in the same process just before and after it, and scaled to 4,000 steps/s.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

GRID_SIDE = 100
SEEDS = 10
REFERENCE_STEPS_PER_S = 4000.0
"""Bare Laikago steps/s of the reference machine (docs/results/bench.md): phase times are also given scaled to it."""
BARE_STEPS = 3000

GOALS = {"plan": 10.0, "compact": 60.0}
"""s, the goals of each phase (at the measured speed scaled to REFERENCE_STEPS_PER_S)."""
MAX_RSS_GOAL_MB = 2048
MAX_FILES_GOAL = 10_000


def overrides(side: int = GRID_SIDE, seeds: int = SEEDS) -> list[str]:
    """The synthetic grid: side x side cells of short trials, ``seeds`` seeds each."""
    values = ",".join(f"{v:.4f}" for v in np.linspace(2.0, 4.5, side))
    return [
        f"grid.axes.cpg.omega_stance=[{values}]",
        f"grid.axes.cpg.omega_swing=[{values}]",
        f"seeds={seeds}",
        "trial.settle_s=0.1",
        "trial.duration_s=0.2",
        "progress=false",
        "n_jobs=1",
    ]


def bare_rate() -> float:
    """Bare stepping of the standing Laikago in this process, steps/s (:func:`bench.harness.bare_steps_per_s`)."""
    from bench.harness import bare_steps_per_s
    from sweep import compose_config, trial_spec
    from sweep.trial.spec import trial_config
    from sweep.trial.world import get_world

    spec = trial_spec(trial_config(compose_config(["mapping.hip_range=0", "mapping.knee_range=0"])))
    return bare_steps_per_s(get_world(spec.robot, spec.sim), BARE_STEPS)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def synthetic_rows(plan, template: dict) -> list[dict]:
    """One stored row a planned trial: the template's outcome with its speed and fall drawn (seeded)."""
    from sweep.run.session import provenance, stored_row
    from sweep.run.store import config_columns

    prov = provenance()
    cells = {c.key: c for c in plan.cells}
    columns: dict[str, dict] = {}
    rng = np.random.default_rng(0)
    rows = []
    for task in plan.tasks:
        cell = cells[task.cell_key]
        if cell.key not in columns:
            columns[cell.key] = config_columns(cell.config)[0]
        speed, fell = float(rng.normal(2.0, 0.5)), bool(rng.random() < 0.1)
        row = {
            **template,
            "trial_key": task.key,
            "speed_bls": speed,
            "distance_m": speed * 0.583 * 0.2,
            "status": "fell" if fell else "ok",
            "fall_cause": "roll" if fell else "",
            "feasible": True,  # the synthetic rows stand for a run judged feasible: its best is found and written
            "infeasible_cause": "",
        }
        rows.append(stored_row(row, cell, task, columns[cell.key], prov))
    return rows


def write_run(run: Path, side: int, seeds: int) -> dict:
    """Plan the grid and store its rows as a sweep's store leaves them at the worst moment: every merged chunk
    (:data:`sweep.run.store.PARTS_PER_CHUNK` rows each, written whole: merging 10^5 single parts would make this
    benchmark far longer) and ``PARTS_PER_CHUNK - 1`` single-trial parts, appended one at a time as the sweep
    appends them. Also times a merge of ``PARTS_PER_CHUNK`` single parts, as a sweep makes one."""
    from sweep import compose_config, run_trial
    from sweep.run.grid_run import check_same_experiment, plan_sweep
    from sweep.run.store import PARTS_PER_CHUNK, ResultStore, config_columns, run_schema, save_config

    cfg = compose_config(overrides(side, seeds))
    t0 = time.perf_counter()
    plan = plan_sweep(cfg)
    planned = time.perf_counter() - t0
    schema = run_schema(config_columns(plan.cells[0].config)[1])
    store = ResultStore(run, schema)
    save_config(run, check_same_experiment(cfg, plan, run))
    template = run_trial(plan.cells[0].config, plan.tasks[0].seed)
    rows = synthetic_rows(plan, template)
    singles = min(len(rows), PARTS_PER_CHUNK - 1)
    bulk = rows[: len(rows) - singles]
    for i in range(0, len(bulk), PARTS_PER_CHUNK):
        part = store.append(bulk[i : i + PARTS_PER_CHUNK])
        os.replace(part, part.with_name(part.name.replace("part-", "chunk-", 1)))
    store = ResultStore(run, schema)  # parts written one a trial from here, as the sweep writes them
    t0 = time.perf_counter()
    for row in rows[len(bulk) :]:
        store.append([row])
    single_s = (time.perf_counter() - t0) / max(singles, 1)
    scratch = ResultStore(run.parent / "merge", schema)  # a sweep's merge: the PARTS_PER_CHUNK-th part makes it
    for i in range(PARTS_PER_CHUNK - 1):
        scratch.append([rows[i % len(rows)]])
    t0 = time.perf_counter()
    scratch.append([rows[(PARTS_PER_CHUNK - 1) % len(rows)]])
    merge_s = time.perf_counter() - t0 - single_s
    return {
        "trials": len(plan.tasks),
        "plan_s": planned,
        "append_s": single_s,
        "merge_s": merge_s,
        "merge_files_after": len(os.listdir(scratch.dir)),
        "chunk_rows": PARTS_PER_CHUNK,
    }


def phase_plan(run: Path, side: int, seeds: int) -> dict:
    """What a resume does before its first trial (sweep.run.grid_run.run_grid, up to its list of trials to run)."""
    from sweep import compose_config
    from sweep.run.grid_run import check_same_experiment, plan_sweep
    from sweep.run.session import RunSession, open_store
    from sweep.run.store import config_columns, run_lock

    cfg = compose_config([*overrides(side, seeds), f"resume={run}"])
    t0 = time.perf_counter()
    session = RunSession(cfg, run, lambda m: None)
    plan = plan_sweep(cfg)
    check_same_experiment(cfg, plan, run)
    config_columns(plan.cells[0].config)
    with run_lock(run):
        store, _ = open_store(run, config_columns(plan.cells[0].config)[1], session.say)
        done = store.done_keys()
    todo = [t for t in plan.tasks if t.key not in done]
    return {"s": time.perf_counter() - t0, "todo": len(todo), "done": len(done)}


def phase_compact(run: Path, side: int, seeds: int) -> dict:
    from sweep import compose_config
    from sweep.run.grid_run import plan_sweep
    from sweep.run.store import ResultStore, config_columns, run_schema

    cfg = compose_config(overrides(side, seeds))
    cell = plan_sweep(compose_config([*overrides(1, 1)])).cells[0]  # the schema: one cell's columns suffice
    del cfg
    t0 = time.perf_counter()
    target = ResultStore(run, run_schema(config_columns(cell.config)[1])).compact()
    return {"s": time.perf_counter() - t0, "bytes": target.stat().st_size}


def phase_analysis(run: Path, which: str) -> dict:
    """``python -m analysis.best`` or ``analysis.heatmap`` on the run, as a user runs it (bench does not import
    analysis: the layers contract); its time and its peak memory (the child's maximum resident set)."""
    args = [str(run)] if which == "best" else [str(run), "--metric", "speed_bls"]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", f"analysis.{which}", *args], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"analysis.{which} failed:\n{proc.stderr[-3000:]}")
    return {
        "s": wall,
        "status": proc.returncode,
        "own_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    }


def child(phase: str, run: Path, side: int, seeds: int) -> None:
    """One phase in this process, bracketed by bare stepping; prints its figures as JSON."""
    bare0 = bare_rate()
    if phase == "write":
        out = write_run(run, side, seeds)
    elif phase == "plan":
        out = phase_plan(run, side, seeds)
    elif phase == "compact":
        out = phase_compact(run, side, seeds)
    else:
        out = phase_analysis(run, phase)
    bare1 = bare_rate()
    out.update(bare=(bare0 + bare1) / 2, peak_rss_mb=out.pop("own_rss_mb", None) or peak_rss_mb())
    print(json.dumps(out))


def in_child(phase: str, run: Path, side: int, seeds: int) -> dict:
    cmd = [sys.executable, "-m", "bench.scale", "--child", phase, "--run", str(run)]
    cmd += [f"--side={side}", f"--seeds={seeds}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"phase {phase} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def disk(run: Path) -> dict:
    files, size, most = 0, 0, 0
    for _, _, names in os.walk(run):
        most = max(most, len(names))
        files += len(names)
    for path in run.rglob("*"):
        if path.is_file():
            size += path.stat().st_size
    return {"files": files, "bytes": size, "most_in_one_dir": most}


def measure(side: int = GRID_SIDE, seeds: int = SEEDS, root: Path | None = None) -> dict:
    """Every figure of the synthetic run (in a temporary folder, removed after)."""
    import shutil

    base = Path(tempfile.mkdtemp(prefix="cpg-scale-", dir=root))
    run = base / "run"
    try:
        out = {"write": in_child("write", run, side, seeds)}
        out["disk_before_compaction"] = disk(run)
        out["plan"] = in_child("plan", run, side, seeds)
        out["compact"] = in_child("compact", run, side, seeds)
        out["disk_after_compaction"] = disk(run)
        out["plan_compacted"] = in_child("plan", run, side, seeds)
        out["best"] = in_child("best", run, side, seeds)
        out["heatmap"] = in_child("heatmap", run, side, seeds)
    finally:
        shutil.rmtree(base, ignore_errors=True)
    return out


def markdown(res: dict) -> str:
    rows = ["| figure | value | bare steps/s beside | in bare steps | at 4,000 steps/s | peak memory | goal |"]
    rows.append("|---|---|---|---|---|---|---|")
    trials = res["write"]["trials"]

    def timed(name: str, key: str, goal: str = "") -> None:
        r = res[key]
        steps = r["s"] * r["bare"]
        scaled = steps / REFERENCE_STEPS_PER_S
        verdict = ""
        goal_s = GOALS.get(key.split("_")[0])
        if goal_s is not None:
            ok = scaled <= goal_s and r["peak_rss_mb"] <= MAX_RSS_GOAL_MB
            verdict = f"<= {goal_s:g} s, <= 2 GB ({'met' if ok else 'missed'})"
        elif goal:
            verdict = f"{goal} ({'met' if r['peak_rss_mb'] <= MAX_RSS_GOAL_MB else 'missed'})"
        rows.append(
            f"| {name} | {r['s']:.2f} s | {r['bare']:.0f} | {steps:,.0f} | {scaled:.2f} s | "
            f"{r['peak_rss_mb']:.0f} MB | {verdict} |"
        )

    w = res["write"]
    rows.append(
        f"| a fresh sweep's planning of the {trials:,} trials (cells checked, keys) | {w['plan_s']:.2f} s | "
        f"{w['bare']:.0f} | {w['plan_s'] * w['bare']:,.0f} | {w['plan_s'] * w['bare'] / REFERENCE_STEPS_PER_S:.2f} s "
        f"| {w['peak_rss_mb']:.0f} MB | |"
    )
    rows.append(f"| one trial's part file (append, fsync) | {w['append_s'] * 1e3:.1f} ms | {w['bare']:.0f} | | | | |")
    rows.append(
        f"| a merge of {w['chunk_rows']:,} parts into a chunk (once every {w['chunk_rows']:,} trials) | "
        f"{w['merge_s']:.2f} s | {w['bare']:.0f} | | | | |"
    )
    timed("resume planning (parts and chunks)", "plan")
    timed("final compaction", "compact")
    timed("resume planning (compacted)", "plan_compacted")
    timed("analysis.best", "best", "<= 2 GB")
    timed("analysis.heatmap (speed_bls)", "heatmap", "<= 2 GB")
    before, after = res["disk_before_compaction"], res["disk_after_compaction"]
    most = before["most_in_one_dir"]
    rows.append(
        f"| files before compaction (most in one directory) | {before['files']:,} ({most:,}) | | | | | "
        f"<= {MAX_FILES_GOAL:,} a directory ({'met' if most <= MAX_FILES_GOAL else 'missed'}) |"
    )
    rows.append(f"| disk before compaction | {before['bytes'] / 2**20:.1f} MB | | | | | |")
    rows.append(f"| files, disk after compaction | {after['files']:,}, {after['bytes'] / 2**20:.1f} MB | | | | | |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m bench.scale", description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=GRID_SIDE, help="cells along each of the two axes (default 100)")
    ap.add_argument("--seeds", type=int, default=SEEDS, help="seeds a cell (default 10)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--run", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, Path(args.run), args.side, args.seeds)
        return 0
    res = measure(args.side, args.seeds)
    print(json.dumps(res, indent=1))
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
