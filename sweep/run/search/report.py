"""The study's part of a search run's summary: its trials, its best, the optimiser's time, and their lines."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from optuna.trial import FrozenTrial, TrialState

from sweep.run.search.space import Settings
from sweep.run.search.study import FINISHED, JOURNAL_NAME, SearchStudy


@dataclass
class Progress:
    """What this run did to the study."""

    asked_s: float = 0.0  # s in study.ask
    told_s: float = 0.0  # s in study.tell and the trial's attributes
    told: int = 0
    reused: int = 0  # points told the result of a cell run before
    resumed: int = 0  # points in flight since a stop, completed
    history: list = field(default_factory=list)  # (number, value, result) of each point told


STABLE = "stable"
"""A point's result when it counts (:func:`sweep.run.search.objective.objective`); any other names a failure."""


def result_of(trial: FrozenTrial) -> str:
    """A finished trial's result: "stable", or why it failed (its told value is then only a failure marker)."""
    return str((trial.user_attrs.get("result") or {}).get("result") or "failed")


def best_stable(trials: list[FrozenTrial], direction: str) -> FrozenTrial | None:
    """The best stable trial (the first of equals, as Optuna's ``best_trial``), or None if no point was stable.

    Optuna's ``best_trial`` also ranks the values that mark a failure (-1 BL/s, a cost of transport of 100).
    """
    stable = [t for t in trials if t.state == TrialState.COMPLETE and result_of(t) == STABLE]
    if not stable:
        return None
    sign = -1.0 if direction == "maximize" else 1.0
    return min(stable, key=lambda t: (sign * float(t.value), t.number))


def study_summary(study: SearchStudy, settings: Settings, progress: Progress, wall_s: float, run_dir: Path) -> dict:
    """The summary's ``search``: counts of the study's trials, the best one, the optimiser's share of the time."""
    trials = study.trials()
    b = best_stable(trials, settings.direction)
    best = None if b is None else {"number": b.number, "value": b.value, "result": STABLE}
    failed = Counter(result_of(t) for t in trials if t.state in FINISHED and result_of(t) != STABLE)
    return {
        "sampler": settings.name,
        "objective": settings.objective,
        "budget": settings.budget,
        "batch": settings.batch,
        "finished": sum(t.state in FINISHED for t in trials),
        "told_now": progress.told,
        "resumed": progress.resumed,
        "reused": progress.reused,
        "in_flight": sum(t.state == TrialState.RUNNING for t in trials),
        "optimizer_s": progress.asked_s + progress.told_s,
        "ask_s": progress.asked_s,
        "tell_s": progress.told_s,
        "wall_s": wall_s,
        "best": best,
        "failed": dict(failed),  # why -> trials, of the finished trials that are not stable
        "journal": str(run_dir / JOURNAL_NAME),
    }


def format_search(s: dict) -> str:
    """The summary's lines about the study."""
    per = s["optimizer_s"] / s["told_now"] if s["told_now"] else math.nan
    wall = s["wall_s"] / s["told_now"] if s["told_now"] else math.nan
    lines = [
        f"search     {s['sampler']}, objective {s['objective']}: {s['finished']} of {s['budget']} trials finished "
        f"({s['told_now']} now, batches of {s['batch']}"
        + (f", {s['resumed']} completed from before the stop" if s["resumed"] else "")
        + (f", {s['reused']} repeated a point already run" if s["reused"] else "")
        + ")"
    ]
    if s["in_flight"]:
        lines.append(f"           {s['in_flight']} trials in flight: resume= completes them")
    b = s["best"]
    if b:
        unit = "BL/s" if s["objective"] == "speed" else "(cost of transport)"
        lines.append(f"           best trial #{b['number']}: {b['value']:.4g} {unit}, {b['result']}")
    elif s["finished"]:
        counts = sorted(s["failed"].items(), key=lambda kv: (-kv[1], kv[0]))
        why = "; ".join(f"{n} trial{'s' if n > 1 else ''}: {why}" for why, n in counts)
        lines.append(f"           no stable point: all {s['finished']} finished trials failed ({why}), so no best")
    if s["told_now"]:
        lines.append(
            f"           optimiser {per * 1e3:.1f} ms a trial (ask + tell), against {wall:.2f} s of wall time a trial"
        )
    lines.append(f"           study {s['journal']} (optuna-dashboard reads it)")
    return "\n".join(lines)
