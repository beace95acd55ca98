"""Rerun one trial of a run's best cell with its time series recorded (for plots and video)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from omegaconf import OmegaConf

from sweep import simulate, trial_spec
from sweep.config.identity import trial_seed
from sweep.config.schema import StabilityConfig
from sweep.trial.episode import Observer, Recording
from sweep.trial.spec import TrialSpec, trial_config

from .best import write_best
from .run import BEST_NAME, load_run


def best_spec(run_dir: Path | str, seed_index: int = 0) -> tuple[Path, TrialSpec, int]:
    """(path of best.yaml, its trial spec, the seed of its trial ``seed_index``); writes best.yaml if missing."""
    run_dir = Path(run_dir)
    path = run_dir / BEST_NAME
    if not path.is_file():
        run = load_run(run_dir)
        limits = StabilityConfig(**{k: float(v) for k, v in run.config.stability.items()})
        path, _ = write_best(run, limits)
    cfg = OmegaConf.load(path)
    seed = trial_seed(trial_config(cfg), seed_index)
    return path, trial_spec(cfg), seed


def record_trial(
    spec: TrialSpec, seed: int, duration_s: float | None = None, observer: Observer | None = None
) -> tuple[dict, Recording]:
    """Simulate ``spec`` with ``seed`` (optionally shorter), keeping every control step's state."""
    if duration_s is not None:
        spec = dataclasses.replace(spec, trial=dataclasses.replace(spec.trial, duration_s=float(duration_s)))
    row, rec = simulate(spec, seed, observer=observer, record=True)
    if rec is None:
        raise RuntimeError(f"the trial failed: {row['error']}")
    return row, rec
