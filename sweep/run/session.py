"""One run into a directory, a grid's or a study's, written once: they differ only in how they make their trials.

A :class:`RunSession` refuses a run of the other kind into the directory and checks the keys of how it runs;
:meth:`RunSession.open` reaches the backend before anything is written (a refused cluster leaves no folder),
locks the directory, opens the store (damaged files set aside), saves ``config.yaml`` and, on a clean exit,
compacts the store and points ``outputs/latest`` at the run; :meth:`RunSession.run` runs trials through the
runner and stores each row as it finishes, counted on the progress bar; :meth:`RunSession.summary` sums it up.
"""

from __future__ import annotations

import datetime as dt
import os
import subprocess
import sys
import time
from collections.abc import Callable, Collection, Iterator
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from sweep.config.errors import StoreError
from sweep.config.identity import HARNESS_VERSION
from sweep.run.checks import check_run_keys, check_run_kind, stability_limits
from sweep.run.grid import Cell, Task
from sweep.run.runner import TrialRunner, backend
from sweep.run.store import (
    COMPACT_NAME,
    RESULTS_DIR,
    ResultStore,
    config_columns,
    load_results,
    run_lock,
    run_schema,
    save_config,
    scan_store,
)
from sweep.run.summary import summarize
from sweep.run.tables import pd

PROJECT_ROOT = Path(__file__).resolve().parent.parent.parent


def stored_row(row: dict, cell: Cell, task: Task, columns: dict, provenance: dict, **extra) -> dict:
    """A finished trial's row as the store keeps it: the cell's config columns, the trial's outcome, provenance,
    and its identity (the cell and the trial)."""
    return {
        **columns,
        **row,
        **provenance,
        "cell_key": cell.key,
        "gait": cell.config["gait"]["name"],
        "robot": cell.spec.robot.name,
        "controller": cell.spec.controller.name,
        "seed": task.seed,
        "seed_index": task.seed_index,
        **extra,
    }


def new_tally() -> dict[str, int]:
    """Counts of a sweep's trials run now, as :func:`tally` keeps them."""
    return {"run": 0, "fell": 0, "error": 0, "sim_steps": 0}


def tally(stats: dict[str, int], row: dict, bar) -> None:
    """Count a finished trial (run, fell, error, physics steps) and show the falls and errors on the progress bar."""
    stats["run"] += 1
    stats["fell"] += row["status"] == "fell"
    stats["error"] += row["status"] == "error"
    stats["sim_steps"] += int(row.get("sim_steps") or 0)
    bar.set_postfix(falls=stats["fell"], errors=stats["error"], refresh=False)
    bar.update()


def provenance() -> dict[str, object]:
    """The harness version, the installed project's version and the git commit, stored with every row."""
    try:
        project_version = version("cpg-gait-harness")
    except PackageNotFoundError:
        project_version = "unknown"
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=5, check=False
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return {"harness_version": HARNESS_VERSION, "project_version": project_version, "git_commit": commit}


def progress_bar(total: int, enabled: bool):
    """The trials' progress bar on stderr (a context manager: it closes on the way out, however the run ends)."""
    from tqdm import tqdm

    return tqdm(total=total, unit="trial", disable=not enabled, dynamic_ncols=True, file=sys.stderr)


def say_above_bar(message: str) -> None:
    """A line for the user on stderr, above the progress bar."""
    from tqdm import tqdm

    tqdm.write(message, file=sys.stderr)


def open_store(run_dir: Path, types: dict, say: Callable[[str], None]) -> tuple[ResultStore, list]:
    """The run's store, once unreadable files are set aside (said with ``say``) and the harness version checked.

    Returns the store and the (file, where, why) of each file set aside. Take :func:`sweep.run.store.run_lock` first.
    """
    scan = scan_store(run_dir)  # each file read once: damaged ones set aside, versions and keys kept
    for path, dest, why in scan.set_aside:
        say(f"set aside {path} ({why}) as {dest}: its trials run again")
    other = sorted(scan.harness_versions - {HARNESS_VERSION})
    if other:
        raise StoreError(
            f"{run_dir} holds results of harness version {other[0]}, this is version {HARNESS_VERSION}: their "
            "results mean different things (sweep/config/identity.py says what changed); start a new run"
        )
    return ResultStore(run_dir, run_schema(types), scanned=scan.keys, say=say), scan.set_aside


def update_latest(run_dir: Path) -> None:
    """Point ``outputs/latest`` (beside the run's date folder) at ``run_dir``, atomically."""
    outputs = _outputs_root(run_dir)
    if outputs is None:
        return
    link = outputs / "latest"
    tmp = outputs / f".latest.{os.getpid()}.{dt.datetime.now().timestamp():.6f}"
    target = os.path.relpath(run_dir.resolve(), outputs.resolve())
    os.symlink(target, tmp)
    os.replace(tmp, link)


def _outputs_root(run_dir: Path) -> Path | None:
    for parent in run_dir.resolve().parents:
        if parent.name == "outputs":
            return parent
    return None


class RunSession:
    """A run of ``cfg`` into ``run_dir``; ``say`` prints a line for the user (stderr, above the progress bar).

    Made before the run plans its trials: a grid into a study's directory (or the reverse) and bad run keys
    (backend, n_jobs, trial_timeout_s, stability) are refused first.
    """

    def __init__(self, cfg: DictConfig, run_dir: Path | str, say: Callable[[str], None] | None = None) -> None:
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.say = say or say_above_bar
        check_run_kind(cfg, self.run_dir)
        check_run_keys(cfg)
        self.limits = stability_limits(cfg)
        self.stats = new_tally()
        self.store: ResultStore | None = None
        self.runner: TrialRunner | None = None
        self.set_aside: list[tuple[Path, Path, str]] = []
        self.results = self.run_dir / RESULTS_DIR / COMPACT_NAME
        self.wall_s = 0.0
        self._provenance: dict[str, object] = {}
        self._columns: dict[str, dict[str, Any]] = {}  # cell key -> its config columns

    @contextmanager
    def open(self, types: dict, config: dict[str, Any]) -> Iterator[ResultStore]:
        """Hold the backend, the directory's lock and the store (columns of ``types``) while the body runs trials.

        ``config`` (plain data) is saved as the run's config.yaml once the store is open. The store is compacted
        and ``outputs/latest`` updated only if the body ends without an error (a stop keeps the part files).
        """
        cfg = self.cfg
        self._provenance = provenance()
        with (
            backend(cfg.backend, cfg.dask.address, int(cfg.n_jobs), bool(cfg.wait_for_workers)) as client,
            run_lock(self.run_dir),
        ):
            self.store, self.set_aside = open_store(self.run_dir, types, self.say)
            save_config(self.run_dir, config)
            self.runner = TrialRunner.for_sweep(cfg, client, say=self.say)
            wall0 = time.perf_counter()
            yield self.store
            self.wall_s = time.perf_counter() - wall0
            self.results = self.store.compact()
        update_latest(self.run_dir)

    def progress(self, total: int):
        """The progress bar of ``total`` trials (off with ``progress=false``)."""
        return progress_bar(total, bool(self.cfg.progress))

    def run(self, todo: list[tuple[Task, Cell]], bar, search: bool = False) -> Iterator[tuple[dict, dict]]:
        """Run the trials of ``todo`` (each with its cell); store each row as it finishes, counted on ``bar``.

        Yields (the runner's row, the row as stored). ``search``: a row carries its cell's index, the study's trial
        number, as ``search_trial``. Call within :meth:`open`.
        """
        if self.store is None or self.runner is None:
            raise RuntimeError("RunSession.run outside RunSession.open")
        by_key = {task.key: (task, cell) for task, cell in todo}
        for row in self.runner.run([task for task, _ in todo]):
            task, cell = by_key[row["trial_key"]]
            extra = {"search_trial": cell.index} if search else {}
            stored = stored_row(row, cell, task, self._columns_of(cell), self._provenance, **extra)
            self.store.append([stored])
            tally(self.stats, row, bar)
            yield row, stored

    def _columns_of(self, cell: Cell) -> dict[str, Any]:
        if cell.key not in self._columns:
            self._columns[cell.key] = config_columns(cell.config)[0]
        return self._columns[cell.key]

    def summary(
        self, axis_keys: list[str], cell_keys: Collection[str] | None = None, trials: int | None = None
    ) -> dict:
        """The run's summary (:func:`sweep.run.summary.summarize`) over the rows of ``cell_keys`` (all the run's
        rows if None); ``trials`` the trials it holds (its rows if None). Call after :meth:`open`."""
        try:
            df = load_results(self.run_dir)
        except FileNotFoundError:  # nothing stored: every point of a study was refused before it ran
            df = pd.DataFrame(columns=["cell_key", "status"])
        cells = list(dict.fromkeys(df["cell_key"])) if cell_keys is None else cell_keys
        held = len(df) if trials is None else trials
        dt_s = float(self.cfg.sim.dt)
        out = summarize(df, axis_keys, cells, held, self.run_dir, self.wall_s, self.stats, dt_s, self.limits)
        out.update(
            results=str(self.results),
            lost_workers=self.runner.lost_workers if self.runner else 0,
            stranded=self.runner.stranded if self.runner else 0,
            set_aside=[str(dest) for _, dest, _ in [*self.set_aside, *(self.store.set_aside if self.store else [])]],
            damaged_in_run=len(self.store.set_aside) if self.store else 0,  # their trials were counted as stored
        )
        return out
