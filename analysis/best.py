"""The best configuration of a run: fastest mean speed (BL/s) among cells that stayed up, stable and feasible.

``python -m analysis.best [RUN] [--objective speed|robust] [--lateral-max M --yaw-max RAD --roll-rms-max RAD
--pitch-rms-max RAD]``
(``make best [RUN=...]``) writes ``best.yaml`` into the run: the complete resolved config of that cell, a
primary config that reruns it with ``python -m sweep --config-dir <run> --config-name best`` (same trial keys,
same metrics). Without a stable cell it says so, writes nothing and exits non-zero. ``--objective robust`` ranks
cells by survival-weighted speed instead (:mod:`sweep.run.selection`), for a run whose seeds were perturbed or
randomised (``randomize=<preset>``); ``python -m analysis.robust`` then tests the choice condition by condition.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
from dataclasses import fields, replace
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from sweep.commands import python_command
from sweep.config.compose import hydra_run_settings
from sweep.config.identity import cell_key
from sweep.config.schema import StabilityConfig
from sweep.run.grid import set_key
from sweep.run.selection import OBJECTIVES, Choice, NoStableCell, select_best
from sweep.trial.spec import trial_config

from .feasibility import excluded_text
from .run import (
    BEST_NAME,
    DEFAULT_RUN,
    PAPER_PHYSICAL_BLS,
    PAPER_SIM_BLS,
    Run,
    RunError,
    cannot_write,
    completion,
    load_run,
)


def best_config(run_cfg: DictConfig, values: dict) -> DictConfig:
    """The run's config with the cell's values in place and a single-point grid: a primary config for Hydra."""
    cfg = copy.deepcopy(run_cfg)
    for key, value in values.items():
        set_key(cfg, key, value)
    OmegaConf.set_struct(cfg, False)
    cfg.grid = {"name": "none", "axes": {}}
    cfg.resume = None
    if "search" in cfg:  # the cell of a study reruns as a single point, not as another study
        cfg.search.name = "none"
    cfg.pop("hydra", None)
    out = OmegaConf.create({"defaults": ["base_config", {"override hydra/job_logging": "stdout"}, "_self_"]})
    return OmegaConf.merge(out, cfg, {"hydra": hydra_run_settings()})


def write_best(run: Run, limits: StabilityConfig, objective: str = "speed") -> tuple[Path, Choice]:
    """Select the best cell and write ``best.yaml`` atomically; RunError (nothing written) if none is stable."""
    try:
        choice = select_best(run.results, run.axis_keys, limits, objective)
    except NoStableCell as exc:
        raise RunError(str(exc)) from None
    cfg = best_config(run.config, choice.values)
    expected = choice.cell_key
    if cell_key(trial_config(cfg)) != expected:  # best.yaml must rerun exactly the chosen cell
        raise RunError(f"internal: best.yaml would not reproduce cell {expected}")
    path = run.path / BEST_NAME
    tmp = path.with_name(f".{BEST_NAME}.tmp")
    how = "" if objective == "speed" else f" by the {objective} objective"
    tmp.write_text(
        f"# The best cell of this run{how} (python -m analysis.best). Rerun it with\n"
        f"#   {python_command()} -m sweep --config-dir {run.path} --config-name best\n" + OmegaConf.to_yaml(cfg)
    )
    os.replace(tmp, path)
    return path, choice


def controller_line(controller: dict) -> str:
    """Which controller ran, with its own keys (a closed-loop CPG's gains): ``controller cpg_feedback (...)``."""
    keys = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in controller.items() if k != "name")
    return f"controller {controller['name']}" + (f" ({keys})" if keys else "")


def report(choice: Choice, run: Run, path: Path) -> str:
    df = run.results
    first = df.iloc[0]
    where = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in choice.values.items())
    bl = f"{first['robot.body_length.definition']} = {first['body_length_m']:.3f} m"
    up = (
        "none fell"
        if choice.objective == "speed"
        else f"of the {choice.survival:.0%} that stayed up; survival-weighted {choice.score:.3f} BL/s"
    )
    partial = completion(run).line()
    planned = int(run.config.get("seeds") or 1)
    seeds = f"{choice.seeds}" + (f" of {planned} planned" if choice.seeds < planned else "")
    lines = [f"partial    {partial}"] if partial else []
    lines += [
        f"best cell  {where or 'the single cell'} ({choice.stable_cells} of {choice.cells} cells stable)"
        + ("" if choice.objective == "speed" else f", by the {choice.objective} objective"),
        f"speed      {choice.speed_bls:.3f} BL/s = {choice.speed_mps:.3f} m/s, {choice.distance_m:.2f} m "
        f"(mean of {seeds} seed(s), {up}), simulated {first['robot']}",
        controller_line(OmegaConf.to_container(OmegaConf.load(path).controller, resolve=True)),
        f"BL         {bl}",
        f"paper      {PAPER_SIM_BLS} BL/s on a simulated Laikago (the paper does not say which length BL is), "
        f"{PAPER_PHYSICAL_BLS} BL/s on the real Bittle",
    ]
    if choice.excluded:
        lines.append(f"excluded   {excluded_text(choice)}")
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
        "saturation_max": "--saturation-max",
    }
    for name, flag in flags.items():
        ap.add_argument(flag, dest=name, type=float, default=None, help=f"stability.{name} (default: the run's)")
    ap.add_argument(
        "--objective",
        choices=OBJECTIVES,
        default="speed",
        help="speed: the fastest cell that kept every seed up (default); robust: the highest survival x mean speed",
    )
    args = ap.parse_args(argv)
    try:
        run = load_run(args.run)
        limits = StabilityConfig(**{k: float(v) for k, v in run.config.stability.items() if k in names})
        limits = replace(limits, **{k: getattr(args, k) for k in flags if getattr(args, k) is not None})
        path, choice = write_best(run, limits, args.objective)
    except RunError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 1
    except OSError as exc:
        if exc.errno is None:
            raise
        sys.stderr.write(cannot_write(exc))
        return 1
    print(report(choice, run, path))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
