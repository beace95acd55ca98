"""A finished (or partial) run as analysis sees it: its resolved config, its trials and its grid axes."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sweep.grid import Axis, parse_axes
from sweep.store import CONFIG_NAME, load_results

DEFAULT_RUN = Path("outputs/latest")
BEST_NAME = "best.yaml"
PAPER_SIM_BLS = 1.94  # the paper's best simulated trot (Laikago), body lengths per second
PAPER_PHYSICAL_BLS = 0.68  # the paper's trot on the real Bittle


class RunError(RuntimeError):
    """A run directory that cannot be analysed (missing, empty, no stable cell...)."""


@dataclass
class Run:
    path: Path
    config: DictConfig
    results: pd.DataFrame
    axes: list[Axis]

    @property
    def axis_keys(self) -> list[str]:
        return [a.key for a in self.axes]


def load_run(path: Path | str = DEFAULT_RUN) -> Run:
    """Load ``<run>/config.yaml`` and ``<run>/results``; RunError saying what is missing otherwise."""
    path = Path(path)
    if not path.exists():
        raise RunError(f"no run at {path} (run `make sweep` first, or pass RUN=<run dir>)")
    path = path.resolve()
    cfg_path = path / CONFIG_NAME
    if not cfg_path.is_file():
        raise RunError(f"{path} is not a run directory: no {CONFIG_NAME} in it")
    cfg = OmegaConf.load(cfg_path)
    try:
        df = load_results(path)
    except FileNotFoundError as exc:
        raise RunError(str(exc)) from None
    return Run(path=path, config=cfg, results=df, axes=parse_axes(cfg.grid.axes))


def write_and_report(make: Callable[[], list[Path]], error_status: int = 1) -> int:
    """Run a command's ``make`` (which writes files and returns their paths); print them, or the error in one line."""
    try:
        paths = make()
    except RunError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return error_status
    for p in paths:
        print(f"wrote {p}")
    return 0
