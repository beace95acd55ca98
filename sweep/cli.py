"""Command-line entry of ``python -m sweep``: Hydra composes the config, :func:`main` hands it to run_sweep."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from .app import format_summary, run_sweep
from .compose import CONF_DIR, HYDRA_VERSION_BASE
from .errors import ConfigError, StoreError
from .overrides import check_overrides
from .schema import register_schemas
from .store import load_results

SHOWN_METRICS = (
    "controller",
    "status",
    "fall_cause",
    "fall_time_s",
    "distance_m",
    "speed_mps",
    "speed_bls",
    "lateral_m",
    "yaw_rad",
    "roll_rms_rad",
    "pitch_rms_rad",
    "height_rms_m",
    "duty_LF",
    "duty_RF",
    "duty_LH",
    "duty_RH",
    "stride_hz",
    "contact_lag_RF",
    "contact_lag_LH",
    "contact_lag_RH",
    "cost_of_transport",
    "sim_steps",
    "wall_s",
    "error",
)


def resume_argv(argv: list[str]) -> list[str]:
    """``resume=<dir>`` means: run into that directory (Hydra's run dir), completing what is missing there."""
    resume = [a.split("=", 1)[1] for a in argv if a.startswith("resume=")]
    if not resume or resume[-1] in ("", "null"):
        return argv
    run = Path(resume[-1])
    if not (run / "results").is_dir():
        sys.stderr.write(f"error: resume={resume[-1]} is not a run directory (no results/ in it)\n")
        raise SystemExit(2)
    return [*(a for a in argv if not a.startswith("hydra.run.dir=")), f"hydra.run.dir={run}"]


HYDRA_FILES = {"config.yaml", "hydra.yaml", "overrides.yaml"}


def _drop_empty_run_dir(run_dir: Path) -> None:
    """A run refused before its first trial leaves no folder behind, if Hydra's own files are all it holds.

    Anything else in it (a user's folder passed as hydra.run.dir, an earlier run) is left untouched.
    """
    if not run_dir.is_dir() or {p.name for p in run_dir.iterdir()} != {".hydra"}:
        return
    hydra_dir = run_dir / ".hydra"
    if not hydra_dir.is_dir() or not {p.name for p in hydra_dir.iterdir()} <= HYDRA_FILES:
        return
    for p in hydra_dir.iterdir():
        p.unlink()
    hydra_dir.rmdir()
    run_dir.rmdir()


def report_single_cell(run_dir: Path) -> str:
    df = load_results(run_dir)
    if df["cell_key"].nunique() != 1:
        return ""
    cols = [c for c in SHOWN_METRICS if c in df.columns]
    table = df.sort_values("seed_index")[["seed_index", "seed", *cols]].set_index("seed_index").T
    return table.to_string(float_format=lambda v: f"{v:.4g}")


def precheck(argv: list[str]) -> None:
    """Check the override keys before Hydra runs (and before it makes a run directory); exit 2 with the reason."""
    try:
        check_overrides(argv)
    except ConfigError as exc:
        sys.stderr.write(f"error: {exc}\n")
        raise SystemExit(2) from None


register_schemas()


@hydra.main(version_base=HYDRA_VERSION_BASE, config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:
        summary = run_sweep(cfg, run_dir, overrides=list(hc.overrides.task))
    except (ConfigError, StoreError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        _drop_empty_run_dir(run_dir)
        raise SystemExit(2) from None
    single = report_single_cell(run_dir)
    if single:
        print(single)
    print(format_summary(summary))
