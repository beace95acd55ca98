"""``python -m bench.journal`` (``make bench ARGS="--part journal"``): the optimiser's own time per trial as a study
grows to 10^4 trials, against the wall time of a trial of that study.

The study is the one ``python -m sweep search=tpe_fast seeds=3`` opens (TPE, multivariate, constant liar, nine
keys, batches of two, its journal through the run's batched backend), asked and told through the same
:class:`sweep.run.search.study.SearchStudy` as a run, with a synthetic objective in place of the trials (a smooth
function of the point, a fifth of the points told as failed), so that 10^4 trials take minutes, not days. Reported:
the ask + tell + flush time per trial over each thousand, and a trial's wall time measured beside it (three seeds
of the study's best point, ``run_trial`` in this process, over the machine's cores, as a run spreads them).
Goal: at most 5 % of a trial at 10^4 trials. Bare Laikago stepping is measured before and after (as
``bench.scale`` does): the times are also given scaled to 4,000 bare steps/s, and a trial's share is against the
trial measured beside, so that a busy machine slows both sides of the ratio. TPE, whose own time grows with the
trials, is grown in windows of 250 to 3,000 trials: the first window past 5 % is said beside the harness's
warning (:data:`sweep.run.search.study.TPE_CHEAP_POINTS`).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from pathlib import Path

TRIALS = 10_000
WINDOW = 1000
GOAL_SHARE = 0.05


def synthetic_value(values: dict[str, float], failed: bool) -> float:
    """A smooth objective over the space (BL/s-like, best inside the box), or the failure value."""
    if failed:
        return -1.0
    score = 0.0
    for key, v in values.items():
        score -= (math.sin(3.0 * float(v)) + 0.3 * float(v)) ** 2 * 0.01 * (1 + len(key) % 3)
    return 3.0 + score


def grow(run_dir: Path, trials: int, window: int, sampler: str = "tpe") -> list[dict]:
    """Ask and tell ``trials`` points in batches, as the run's loop does; the time per trial of each window, and
    its part in ``study.ask`` (the sampler's model) and in telling and flushing (the journal)."""
    import numpy as np

    from sweep import compose_config
    from sweep.run.search.space import check_settings
    from sweep.run.search.study import open_study
    from sweep.trial.spec import trial_config

    cfg = compose_config(["search=tpe_fast", f"search.name={sampler}", "seeds=3", f"search.budget={trials}"])
    settings = check_settings(cfg, trial_config(cfg))
    study = open_study(settings, run_dir, lambda m: None)
    dists = {p.key: p.distribution() for p in settings.params}
    rng = np.random.default_rng(0)
    out, spent, asking, done = [], 0.0, 0.0, 0
    while done < trials:
        t0 = time.perf_counter()
        batch = [study.ask(dists) for _ in range(min(settings.batch, trials - done))]
        asking += time.perf_counter() - t0
        study.flush()
        for number, values in batch:
            failed = bool(rng.random() < 0.2)
            value = synthetic_value(values, failed)
            study.tell(number, value, {"result": "fell" if failed else "stable", "speed_bls": value})
        study.flush()
        spent += time.perf_counter() - t0
        done += len(batch)
        if done % window == 0:
            out.append({"trials": done, "s_per_trial": spent / window, "ask_s_per_trial": asking / window})
            spent = asking = 0.0
    return out


def trial_wall_s(n_jobs: int) -> float:
    """Wall time of one study trial (a point of three seeds) on ``n_jobs`` cores: its seeds' trials run here."""
    from sweep import compose_config, run_trial
    from sweep.config.identity import trial_seed
    from sweep.trial.spec import trial_config

    cfg = trial_config(compose_config(["experiment=laikago_fast", "grid=none"]))
    run_trial(cfg, trial_seed(cfg, 0))  # engine loaded, CPG compiled
    t0 = time.perf_counter()
    for index in range(3):
        run_trial(cfg, trial_seed(cfg, index))
    return (time.perf_counter() - t0) / min(n_jobs, 3)


SAMPLER_TRIALS = {"random": TRIALS, "cmaes": TRIALS, "tpe": 3000}
"""Trials grown for each sampler: TPE's own time grows with the trials (its Parzen estimators are built over all
of them at every ask), so its 10^4 would take this benchmark hours; its growth is measured to 3,000, past the
TPE_CHEAP_POINTS beyond which the harness warns."""
SAMPLER_WINDOW = {"tpe": 250}
"""Trials a window, where not :data:`WINDOW`: TPE's in quarters of a thousand, to see where it passes 5 %."""
REFERENCE_STEPS_PER_S = 4000.0
"""Bare Laikago steps/s of the reference machine (docs/results/bench.md): times are also given scaled to it."""
IDLE_TRIAL_S = 0.87
"""s, a study trial's wall time on the reference machine (docs/results/bench.md): the optimiser's time scaled to
REFERENCE_STEPS_PER_S is also given as a share of it."""


def bare_rate() -> float:
    """Bare stepping of the standing Laikago in this process, steps/s (:func:`bench.scale.bare_rate`)."""
    from bench.scale import bare_rate as rate

    return rate()


def markdown(res: dict, n_jobs: int) -> str:
    from sweep.run.search.study import TPE_CHEAP_POINTS

    trial = (res["trial_before_s"] + res["trial_after_s"]) / 2
    bare = (res["bare_before"] + res["bare_after"]) / 2
    scale = bare / REFERENCE_STEPS_PER_S  # a time here x scale = the time at REFERENCE_STEPS_PER_S
    lines = [
        f"A study trial (3 seeds over {n_jobs} cores), beside: {trial:.2f} s (before {res['trial_before_s']:.2f}, "
        f"after {res['trial_after_s']:.2f}), {trial * scale:.2f} s at {REFERENCE_STEPS_PER_S:,.0f} bare steps/s; bare "
        f"stepping {bare:,.0f} steps/s (before {res['bare_before']:,.0f}, after {res['bare_after']:,.0f}).",
        "",
        "| sampler | study trials | ask + tell + flush, a trial | at 4,000 steps/s | of it, ask (the model) | "
        f"share of a trial beside | share of {IDLE_TRIAL_S:g} s at 4,000 steps/s | goal |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for sampler, windows in res["samplers"].items():
        passed = next((w for w in windows if w["s_per_trial"] / trial > GOAL_SHARE), None)
        for w in windows:
            share = w["s_per_trial"] / trial
            goal = ""
            if w is windows[-1]:
                verdict = "met" if share <= GOAL_SHARE else "missed"
                at = "" if w["trials"] >= TRIALS else f" at {w['trials']:,} trials"
                goal = f"<= {GOAL_SHARE:.0%} ({verdict}{at})"
            if w is passed:
                goal = f"past {GOAL_SHARE:.0%} from here" + (f"; {goal}" if goal else "")
            each, asked = w["s_per_trial"] * 1e3, w["ask_s_per_trial"] * 1e3
            idle = each * scale / 1e3 / IDLE_TRIAL_S
            lines.append(
                f"| {sampler} | {w['trials'] - w['window'] + 1:,}–{w['trials']:,} | {each:.1f} ms | "
                f"{each * scale:.1f} ms | {asked:.1f} ms | {share:.2%} | {idle:.2%} | {goal} |"
            )
        if sampler == "tpe":
            first = "none" if passed is None else f"{passed['trials'] - passed['window'] + 1:,}"
            lines.append(
                f"| tpe | first trial of the first window past {GOAL_SHARE:.0%}: {first} | | | | | | harness warns "
                f"beyond {TPE_CHEAP_POINTS:,} (TPE_CHEAP_POINTS) |"
            )
    return "\n".join(lines) + "\n"


def run(samplers: dict[str, int]) -> tuple[dict, str]:
    import shutil

    n_jobs = os.cpu_count() or 1
    res: dict = {"bare_before": bare_rate(), "trial_before_s": trial_wall_s(n_jobs), "samplers": {}}
    for sampler, trials in samplers.items():
        root = Path(tempfile.mkdtemp(prefix=f"cpg-journal-{sampler}-"))
        window = min(SAMPLER_WINDOW.get(sampler, WINDOW), trials)
        try:
            windows = grow(root, trials, window, sampler)
            for w in windows:
                w["window"] = window
            res["samplers"][sampler] = windows
            res[f"journal_bytes_{sampler}"] = (root / "search.journal").stat().st_size
        finally:
            shutil.rmtree(root, ignore_errors=True)
    res["trial_after_s"] = trial_wall_s(n_jobs)
    res["bare_after"] = bare_rate()
    return res, markdown(res, n_jobs)


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m bench.journal", description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every sampler's trials (a quick look: 0.1)")
    ap.add_argument("--samplers", default=",".join(SAMPLER_TRIALS), help="which samplers (default: all three)")
    args = ap.parse_args(argv)
    chosen = args.samplers.split(",")
    res, text = run({k: max(WINDOW // 10, int(v * args.scale)) for k, v in SAMPLER_TRIALS.items() if k in chosen})
    print(json.dumps(res, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
