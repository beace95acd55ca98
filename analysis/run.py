"""A finished (or partial) run as analysis sees it: its resolved config, its trials and its grid axes."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from sweep.config.errors import ConfigError, StoreError
from sweep.config.schema import TRIAL_GROUPS
from sweep.run.grid import Axis, parse_axes
from sweep.run.store import CONFIG_NAME, load_results, run_writer
from sweep.run.summary import BEST_NAME as BEST_NAME  # the one name, re-exported for analysis
from sweep.trial.row import RETRIED_KINDS

DEFAULT_RUN = Path("outputs/latest")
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
    check_one_trial_each(df, path)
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


@dataclass(frozen=True)
class Completion:
    """How much of what the run's config.yaml plans is stored, and whether a sweep is writing the run now."""

    planned: int | None  # trials of the grid config.yaml describes (cells x seeds), points of a study's budget
    stored: int  # of them, finished: a row that ran, or an error a resume does not retry
    unit: str  # "trials" (a grid) or "points" (a study)
    plan: str  # what was planned, for the user: "4 cells x 3 seeds"
    writer: str | None  # pid of the sweep writing the run now

    @property
    def complete(self) -> bool:
        return self.writer is None and (self.planned is None or self.stored >= self.planned)

    def line(self) -> str:
        """ "" for a complete run; else one sentence on what is missing and why it may be."""
        if self.complete:
            return ""
        held = f"{self.stored} of {self.planned} planned {self.unit} are in ({self.plan} in {CONFIG_NAME})"
        if self.writer is not None:
            return f"a sweep (pid {self.writer}) is still writing this run: {held}"
        return f"{held}: the run was stopped or some trials failed; resume=<run> completes it"


def completion(run: Run) -> Completion:
    """What of the run's plan (its config.yaml: the grid's cells x seeds, or a study's budget) is stored."""
    cfg, df = run.config, run.results
    writer = run_writer(run.path)
    seeds = int(cfg.get("seeds") or 1)
    first = int(cfg.get("seed_offset") or 0)
    if cfg.grid.get("name") == "search":
        return _study_completion(run, writer)
    cells = 1
    for axis in run.axes:
        cells *= len(axis.values)
    finished = df["status"].ne("error") | ~df["error_kind"].isin(RETRIED_KINDS)
    mine = df[finished & df["seed_index"].between(first, first + seeds - 1)]
    stored = len(mine.drop_duplicates(["cell_key", "seed_index"]))
    plan = f"{cells} cell{'s' if cells != 1 else ''} x {seeds} seed{'s' if seeds != 1 else ''}"
    return Completion(cells * seeds, stored, "trials", plan, writer)


def _study_completion(run: Run, writer: str | None) -> Completion:
    """A study's points told against its budget (its journal); the budget unknown if the journal cannot be read."""
    from sweep.run.search import load_study
    from sweep.run.search.study import FINISHED

    budget = int(run.config.search.get("budget") or 0)
    try:
        told = sum(t.state in FINISHED for t in load_study(run.path).get_trials(deepcopy=False))
    except (FileNotFoundError, KeyError, ConfigError):
        return Completion(None, 0, "points", f"search.budget={budget}", writer)
    return Completion(budget, told, "points", f"search.budget={budget}", writer)


def check_one_trial_each(df: pd.DataFrame, path: Path) -> None:
    """RunError if two trials share a cell and seed index, or two cells a study trial's number: the rows of an
    input file edited between a run and its resume, or of a journal that lost records, which any mean or ranking
    would mix (a resume refuses both now; a run resumed before it did is named here)."""
    twice = df[df.duplicated(["cell_key", "seed_index"], keep=False)]
    if len(twice):
        cell, index = twice.iloc[0][["cell_key", "seed_index"]]
        rows = df[df["cell_key"] == cell]
        raise RunError(
            f"{path}: cell {cell} holds {len(rows)} trials of {rows['seed_index'].nunique()} seed indices "
            f"(seed index {index} twice, with other trial keys): a file its trials read (a skill file, the URDF) "
            "changed between the run and a resume, so its means would mix two gaits; run it again into a new directory"
        )
    if "search_trial" in df.columns:
        cells = df.groupby("search_trial")["cell_key"].nunique()
        numbers = [int(n) for n in cells[cells > 1].index]
        if numbers:
            raise RunError(
                f"{path}: study trial(s) {', '.join(map(str, numbers[:5]))} each hold rows of two points (the "
                "journal lost records and a resume gave their numbers to new points), so their ranking would mix "
                "them; run the study again into a new directory"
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
