"""``python -m bench.search`` (``make bench-search``): how many trials a sampler needs to find a gait the grid found.

The target is 95 % of the speed of the best stable cell of ``grid=gains seeds=1`` (324 cells), measured first on
this code (``--reference BLS`` skips that). Each sampler (TPE, CMA-ES, random) then searches the same four keys
over the same ranges (the shipped ``search.space``) with full-length trials and ``seeds=1``, as the grid's
cells were run, once per optimiser seed, until a stable point reaches the target or ``--cap`` trials. Reported:
the median over the optimiser seeds of the trials needed (a study that never got there counts as over the cap),
and the optimiser's own time per trial (ask + tell) against a trial's wall time. ``--overhead N`` also runs one
TPE study of N trials to the end, for the time per trial at that size.

Writes ``outputs/bench/search_<date>.md`` (a Markdown table, as in docs/results/search.md) and keeps every run under
``outputs/bench/search/`` (each a run directory: ``make optimize-report RUN=...`` reads it).
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import shutil
import statistics
import sys
import time
from pathlib import Path

from bench.harness import machine
from sweep import compose_config
from sweep.cli import run_sweep
from sweep.run.checks import stability_limits
from sweep.run.search import load_study, run_search
from sweep.run.selection import select_best
from sweep.run.store import load_results

SAMPLERS = ("tpe", "cmaes", "random")
GRID = ["grid=gains", "seeds=1", "progress=false"]
SHARE = 0.95


def grid_reference(root: Path, fresh: bool) -> tuple[float, dict, float]:
    """(speed, cell, wall s) of the best stable cell of grid=gains seeds=1, run into ``root/grid-gains``."""
    run = root / "grid-gains"
    if fresh and run.exists():
        shutil.rmtree(run)
    t0 = time.perf_counter()
    cfg = compose_config(GRID)
    run_sweep(cfg, run, say=lambda m: None)  # a finished run has nothing left to do: reused
    wall = time.perf_counter() - t0
    choice = select_best(load_results(run), ["cpg.omega_stance", "cpg.omega_swing", *_gains()], stability_limits(cfg))
    return choice.speed_bls, choice.values, wall


def _gains() -> list[str]:
    return ["mapping.hip_range", "mapping.knee_range"]


def one_study(root: Path, sampler: str, seed: int, budget: int, target: float | None) -> dict:
    """One study from scratch; the number of the first stable trial at >= target (None if none), and timings."""
    run = root / f"{sampler}-seed{seed}-budget{budget}"
    if run.exists():
        shutil.rmtree(run)
    cfg = compose_config([f"search={sampler}", f"search.budget={budget}", f"search.seed={seed}", "seeds=1"])
    cfg.progress = False
    until = (lambda v: v >= target) if target is not None else None
    summary = run_search(cfg, run, [], lambda m: None, until=until)
    s = summary["search"]
    df = load_results(run)
    hit = None
    if target is not None:
        for t in load_study(run).get_trials(deepcopy=False):
            r = t.user_attrs.get("result") or {}
            if r.get("result") == "stable" and t.value is not None and t.value >= target:
                hit = t.number + 1 if hit is None else min(hit, t.number + 1)
    return {
        "sampler": sampler,
        "seed": seed,
        "trials": s["finished"],
        "hit": hit,
        "best": s["best"]["value"] if s["best"] else math.nan,
        "optimizer_s": s["optimizer_s"],
        "told": s["told_now"],
        "wall_s": s["wall_s"],
        "trial_wall_s": float(df["wall_s"].mean()),
        "run": str(run),
    }


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m bench.search", description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="optimiser seeds per sampler (default 5)")
    ap.add_argument("--cap", type=int, default=150, help="trials at most per study (default 150)")
    ap.add_argument("--reference", type=float, default=None, help="the grid's best BL/s (default: run grid=gains)")
    ap.add_argument("--samplers", default=",".join(SAMPLERS), help="comma-separated (default tpe,cmaes,random)")
    ap.add_argument("--overhead", type=int, default=300, help="trials of one full TPE study for the overhead (0: none)")
    ap.add_argument("--fresh", action="store_true", help="rerun the grid even if outputs/bench/search has it")
    return ap


def _reference(root: Path, given: float | None, fresh: bool) -> tuple[float, str]:
    """The grid's best speed (BL/s), given or measured, and the line that says where it came from."""
    if given is not None:
        return given, f"reference given: {given:.3f} BL/s"
    ref, cell, wall = grid_reference(root, fresh)
    where = ", ".join(f"{k.split('.')[-1]}={v:g}" for k, v in cell.items())
    return ref, f"grid=gains seeds=1 (324 trials, {wall:.0f} s): best stable cell {where}: {ref:.3f} BL/s"


def _run_studies(root: Path, samplers: list[str], seeds: int, cap: int, target: float) -> list[dict]:
    """Every sampler's studies, one per optimiser seed, each said on stderr as it ends."""
    rows = []
    for sampler in samplers:
        for seed in range(seeds):
            r = one_study(root, sampler, seed, cap, target)
            rows.append(r)
            got = f"hit at {r['hit']}" if r["hit"] else f"no hit in {r['trials']}"
            ms = 1e3 * r["optimizer_s"] / max(r["told"], 1)
            print(
                f"{sampler:6} seed {seed}: {got} trials, best {r['best']:.3f} BL/s, optimiser {ms:.1f} ms/trial",
                file=sys.stderr,
            )
    return rows


def _table(rows: list[dict], samplers: list[str], target: float, seeds: int, cap: int) -> list[str]:
    """The Markdown table of trials to target, one line per sampler, with the line that explains it."""
    lines = [
        f"Target: {SHARE:.0%} of the best stable grid=gains cell = {target:.3f} BL/s (seeds=1, full-length trials). "
        f"Trials to reach it, {seeds} optimiser seeds each, a study stopped at the first stable point at or "
        f"above it, or at {cap} trials (counted as > {cap}). The grid: 324 trials.",
        "",
        "| sampler | median trials to target | per seed | reached | best BL/s (median) | optimiser ms/trial | "
        "trial wall s | optimiser / trial wall |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for sampler in samplers:
        mine = [r for r in rows if r["sampler"] == sampler]
        hits = [r["hit"] if r["hit"] else math.inf for r in mine]
        med = statistics.median(hits)
        per = ", ".join(str(h) if math.isfinite(h) else f">{cap}" for h in hits)
        opt = sum(r["optimizer_s"] for r in mine) / max(sum(r["told"] for r in mine), 1)
        trial_wall = statistics.median(r["trial_wall_s"] for r in mine)
        lines.append(
            f"| {sampler} | {f'{med:g}' if math.isfinite(med) else f'>{cap}'} | {per} | "
            f"{sum(math.isfinite(h) for h in hits)}/{len(hits)} | "
            f"{statistics.median(r['best'] for r in mine):.3f} | {1e3 * opt:.1f} | {trial_wall:.2f} | "
            f"{opt / trial_wall:.2%} |"
        )
    return lines


def _overhead(root: Path, budget: int) -> list[str]:
    """One TPE study of ``budget`` trials run to the end: the optimiser's time per trial, as lines of the report."""
    r = one_study(root, "tpe", 0, budget, None)
    per = r["optimizer_s"] / max(r["told"], 1)
    return [
        "",
        f"Overhead at budget {budget} (one TPE study run to the end, batches of 2 on 2 workers): "
        f"the optimiser's own time {1e3 * per:.1f} ms per trial (ask + tell, journal included), "
        f"{per / r['trial_wall_s']:.1%} of a trial's wall time ({r['trial_wall_s']:.2f} s) and "
        f"{per / (r['wall_s'] / max(r['told'], 1)):.1%} of the study's wall time per trial "
        f"({r['wall_s'] / max(r['told'], 1):.2f} s with 2 trials at a time); best {r['best']:.3f} BL/s.",
    ]


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    root = Path("outputs/bench/search")  # not outputs/<date>: a benchmark must not move outputs/latest
    root.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    ref, note = _reference(root, args.reference, args.fresh)
    target = SHARE * ref
    samplers = args.samplers.split(",")
    rows = _run_studies(root, samplers, args.seeds, args.cap, target)
    lines = _table(rows, samplers, target, args.seeds, args.cap)
    if args.overhead:
        lines += _overhead(root, args.overhead)
    info = machine()
    text = "\n".join(
        [
            "Machine: " + ", ".join(f"{k} {v}" for k, v in info.items()) + ".",
            "",
            note,
            "",
            *lines,
            "",
            f"Benchmark wall time: {time.perf_counter() - t_start:.0f} s.",
        ]
    )
    out = Path("outputs/bench") / f"search_{dt.datetime.now().strftime('%Y-%m-%d_%H-%M-%S')}.md"
    out.write_text(text + "\n")
    print(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
