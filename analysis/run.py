"""A finished (or partial) run as analysis sees it: its resolved config, its trials and its grid axes."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import StoreError
from sweep.config.schema import TRIAL_GROUPS
from sweep.run.grid import Axis, parse_axes
from sweep.run.store import CONFIG_NAME, load_results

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


def load_run(path: Path | str = DEFAULT_RUN, on_damaged: Callable[[Path, str], None] | None = None) -> Run:
    """Load ``<run>/config.yaml`` and ``<run>/results``; RunError saying what is missing otherwise.

    A results file that cannot be read is skipped and named to ``on_damaged`` (default: a warning on stderr).
    """
    path = Path(path)
    if not path.exists():
        raise RunError(f"no run at {path} (run `make sweep` first, or pass RUN=<run dir>)")
    path = path.resolve()
    cfg_path = path / CONFIG_NAME
    if not cfg_path.is_file():
        raise RunError(f"{path} is not a run directory: no {CONFIG_NAME} in it")
    cfg = OmegaConf.load(cfg_path)
    try:
        df = load_results(path) if on_damaged is None else load_results(path, on_damaged)
    except (FileNotFoundError, StoreError) as exc:
        raise RunError(str(exc)) from None
    axes = parse_axes(cfg.grid.axes)
    check_axes(df, [a.key for a in axes], path)
    return Run(path=path, config=cfg, results=df, axes=axes)


def check_axes(df: pd.DataFrame, axis_keys: list[str], path: Path) -> None:
    """RunError if the rows of one grid point (gait and axis values) come from more than one cell.

    Their config then differs in a key that the run's config.yaml does not sweep: every mean over "seeds" would
    average over that key (an old run whose config.yaml was overwritten by a smaller grid).
    """
    keys = ["gait", *(k for k in axis_keys if k in df.columns)]
    cells = df.groupby(keys, dropna=False)["cell_key"].nunique()
    if not (cells > 1).any():
        return
    others = [c for c in df.columns if c.split(".", 1)[0] in TRIAL_GROUPS and c not in axis_keys]
    varying = [c for c in others if df[c].nunique(dropna=False) > 1]
    raise RunError(
        f"{path}: its rows differ in {', '.join(varying[:4]) or 'a config key'}, which {CONFIG_NAME} does not "
        f"list as a grid axis (its axes: {', '.join(axis_keys) or 'none'}), so any mean over seeds would mix them; "
        f"resume the run with those axes added (+grid.axes.<key>=[values]) so that its {CONFIG_NAME} says so"
    )


def cannot_write(exc: OSError) -> str:
    """The one line for a write the disk refused (a read-only run folder, a full disk): which file, why."""
    where = f" {exc.filename}" if exc.filename else ""
    return f"error: cannot write{where}: {exc.strerror or exc}\n"


def write_and_report(make: Callable[[], list[Path]], error_status: int = 1) -> int:
    """Run a command's ``make`` (which writes files and returns their paths); print them, or the error in one line."""
    try:
        paths = make()
    except RunError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return error_status
    except OSError as exc:
        if exc.errno is None:  # not the disk's refusal: a bug to report in full
            raise
        sys.stderr.write(cannot_write(exc))
        return 1
    for p in paths:
        print(f"wrote {p}")
    return 0
