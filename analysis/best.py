"""The best configuration of a run: fastest mean speed (BL/s) among cells that stayed up and stayed stable.

``python -m analysis.best [RUN] [--lateral-max M --yaw-max RAD --roll-rms-max RAD --pitch-rms-max RAD]``
(``make best [RUN=...]``) writes ``best.yaml`` into the run: the complete resolved config of that cell, a
primary config that reruns it with ``python -m sweep --config-dir <run> --config-name best`` (same trial keys,
same metrics). Without a stable cell it says so, writes nothing and exits non-zero.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
from dataclasses import dataclass, fields, replace
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sweep.config import HYDRA_RUN, StabilityConfig, cell_key, trial_config
from sweep.grid import set_key
from sweep.shell import python_command

from .run import BEST_NAME, DEFAULT_RUN, PAPER_PHYSICAL_BLS, PAPER_SIM_BLS, Run, RunError, load_run


@dataclass(frozen=True)
class Choice:
    cell_key: str
    values: dict  # axis key -> value
    speed_bls: float
    speed_mps: float
    distance_m: float
    seeds: int
    stable_cells: int
    cells: int
    excluded: dict  # reason -> number of cells (a cell may fail several limits)
    on_edge: list  # axis keys at whose first or last value the chosen cell sits


def cell_summary(df: pd.DataFrame, axis_keys: list[str]) -> pd.DataFrame:
    """Per cell: means over seeds of the stability metrics and the speed, and whether every seed stayed up."""
    g = df.groupby("cell_key", sort=True)
    out = g.agg(
        speed_bls=("speed_bls", "mean"),
        speed_mps=("speed_mps", "mean"),
        distance_m=("distance_m", "mean"),
        lateral_m=("lateral_m", lambda s: s.abs().mean()),
        yaw_rad=("yaw_rad", lambda s: s.abs().mean()),
        roll_rms_rad=("roll_rms_rad", "mean"),
        pitch_rms_rad=("pitch_rms_rad", "mean"),
        seeds=("trial_key", "count"),
        all_ok=("status", lambda s: bool((s == "ok").all())),
    )
    for key in axis_keys:
        out[key] = g[key].first()
    return out.reset_index()


def limit_checks(summary: pd.DataFrame, limits: StabilityConfig) -> dict[str, pd.Series]:
    """Per reason, which cells fail it: a seed fell or failed, or a mean outside a stability limit."""
    return {
        "a seed fell or failed": ~summary["all_ok"],
        f"lateral drift > {limits.lateral_max_frac:g} x distance": summary["lateral_m"]
        > limits.lateral_max_frac * summary["distance_m"],
        f"|yaw| > {limits.yaw_max_rad:g} rad": summary["yaw_rad"] > limits.yaw_max_rad,
        f"roll RMS > {limits.roll_rms_max_rad:g} rad": summary["roll_rms_rad"] > limits.roll_rms_max_rad,
        f"pitch RMS > {limits.pitch_rms_max_rad:g} rad": summary["pitch_rms_rad"] > limits.pitch_rms_max_rad,
    }


def stable_cells(summary: pd.DataFrame, limits: StabilityConfig) -> pd.DataFrame:
    """Cells where no seed fell or failed and the mean drift (relative to the distance walked), |yaw| and
    roll/pitch RMS keep within ``limits``."""
    failing = pd.concat(limit_checks(summary, limits), axis=1).any(axis=1)
    return summary[~failing]


def select_best(df: pd.DataFrame, axis_keys: list[str], limits: StabilityConfig) -> Choice:
    """The stable cell with the highest mean speed_bls; ties go to the smaller axis values, then the cell key."""
    summary = cell_summary(df, axis_keys)
    stable = stable_cells(summary, limits)
    excluded = {reason: int(fails.sum()) for reason, fails in limit_checks(summary, limits).items() if fails.any()}
    if stable.empty:
        why = "; ".join(f"{n} cells: {reason}" for reason, n in excluded.items())
        raise RunError(
            f"no stable cell among {len(summary)} ({why}); loosen the limits (python -m analysis.best --help) "
            "or sweep elsewhere"
        )
    ranked = stable.sort_values(
        ["speed_bls", *axis_keys, "cell_key"], ascending=[False, *([True] * len(axis_keys)), True], kind="stable"
    )
    top = ranked.iloc[0]
    return Choice(
        cell_key=str(top["cell_key"]),
        values={k: top[k].item() if hasattr(top[k], "item") else top[k] for k in axis_keys},
        speed_bls=float(top["speed_bls"]),
        speed_mps=float(top["speed_mps"]),
        distance_m=float(top["distance_m"]),
        seeds=int(top["seeds"]),
        stable_cells=len(stable),
        cells=len(summary),
        excluded=excluded,
        on_edge=[k for k in axis_keys if summary[k].nunique() > 1 and top[k] in (summary[k].min(), summary[k].max())],
    )


def best_config(run_cfg: DictConfig, values: dict) -> DictConfig:
    """The run's config with the cell's values in place and a single-point grid: a primary config for Hydra."""
    cfg = copy.deepcopy(run_cfg)
    for key, value in values.items():
        set_key(cfg, key, value)
    OmegaConf.set_struct(cfg, False)
    cfg.grid = {"name": "none", "axes": {}}
    cfg.resume = None
    cfg.pop("hydra", None)
    out = OmegaConf.create({"defaults": ["base_config", {"override hydra/job_logging": "stdout"}, "_self_"]})
    return OmegaConf.merge(out, cfg, {"hydra": HYDRA_RUN})


def write_best(run: Run, limits: StabilityConfig) -> tuple[Path, Choice]:
    """Select the best cell and write ``best.yaml`` atomically; RunError (nothing written) if none is stable."""
    choice = select_best(run.results, run.axis_keys, limits)
    cfg = best_config(run.config, choice.values)
    expected = choice.cell_key
    if cell_key(trial_config(cfg)) != expected:  # best.yaml must rerun exactly the chosen cell
        raise RunError(f"internal: best.yaml would not reproduce cell {expected}")
    path = run.path / BEST_NAME
    tmp = path.with_name(f".{BEST_NAME}.tmp")
    tmp.write_text(
        "# The best cell of this run (python -m analysis.best). Rerun it with\n"
        f"#   {python_command()} -m sweep --config-dir {run.path} --config-name best\n" + OmegaConf.to_yaml(cfg)
    )
    os.replace(tmp, path)
    return path, choice


def report(choice: Choice, run: Run, path: Path) -> str:
    df = run.results
    first = df.iloc[0]
    where = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in choice.values.items())
    bl = f"{first['robot.body_length.definition']} = {first['body_length_m']:.3f} m"
    lines = [
        f"best cell  {where or 'the single cell'} ({choice.stable_cells} of {choice.cells} cells stable)",
        f"speed      {choice.speed_bls:.3f} BL/s = {choice.speed_mps:.3f} m/s, {choice.distance_m:.2f} m "
        f"(mean of {choice.seeds} seed(s), none fell), simulated {first['robot']}",
        f"BL         {bl}",
        f"paper      {PAPER_SIM_BLS} BL/s on a simulated Laikago (the paper does not say which length BL is), "
        f"{PAPER_PHYSICAL_BLS} BL/s on the real Bittle",
    ]
    if choice.excluded:
        lines.append("excluded   " + "; ".join(f"{n} cells: {r}" for r, n in choice.excluded.items()))
    if choice.on_edge:
        lines.append(
            f"note       the best cell is at the edge of the grid in {', '.join(choice.on_edge)}: "
            "the optimum may lie beyond it"
        )
    lines += [
        f"wrote      {path}",
        f"rerun      {python_command()} -m sweep --config-dir {run.path} --config-name best",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m analysis.best", description=__doc__.splitlines()[0])
    ap.add_argument("run", nargs="?", default=str(DEFAULT_RUN), help="run directory (default outputs/latest)")
    names = {f.name: f for f in fields(StabilityConfig)}
    flags = {
        "lateral_max_frac": "--lateral-max-frac",
        "yaw_max_rad": "--yaw-max",
        "roll_rms_max_rad": "--roll-rms-max",
        "pitch_rms_max_rad": "--pitch-rms-max",
    }
    for name, flag in flags.items():
        ap.add_argument(flag, dest=name, type=float, default=None, help=f"stability.{name} (default: the run's)")
    args = ap.parse_args(argv)
    try:
        run = load_run(args.run)
        limits = StabilityConfig(**{k: float(v) for k, v in run.config.stability.items() if k in names})
        limits = replace(limits, **{k: getattr(args, k) for k in flags if getattr(args, k) is not None})
        path, choice = write_best(run, limits)
    except RunError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 1
    print(report(choice, run, path))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
