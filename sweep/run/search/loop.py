"""A study's run: points asked a batch at a time, their seeds' trials run into the run's store, each point told.

Points are asked ``search.batch`` at a time; each is told its objective once all its seeds are back, and the
next batch is asked when the whole batch is told: the proposals depend on the config, the seed and the batch,
never on how many workers run them or in which order they finish. A resume first completes the points that were
in flight (seeds already stored are not rerun), then asks new points until the study holds ``budget`` finished
trials: none is lost, none runs twice; a budget below the trials the study holds is refused before anything is
written. The resume's sampler is the one saved at the stop (:mod:`.study`) and its batches start where an
uninterrupted run's do (at multiples of ``search.batch``; a batch a budget cut short is completed first), so a
study stopped (SIGKILL, Ctrl-C, a budget reached and then raised) and resumed asks the points of one run
uninterrupted. Except: the points completing a batch cut short are asked with its first points told, not in
flight, which TPE's model (after its random start) counts, so from them on the points may differ; another
search.batch on resume cuts other batches. A point whose cell was run before (a repeated choice) is told the same
result without running again. The steps every run shares are :class:`sweep.run.session.RunSession`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from optuna.trial import TrialState

from sweep.config.errors import ConfigError
from sweep.config.identity import cell_text
from sweep.run.checks import check_same_inputs, search_name
from sweep.run.grid import Axis, Cell, Task, cell_tasks, model_key, nested_axes
from sweep.run.search.objective import FAILED_COT, FAILED_SPEED_BLS, objective
from sweep.run.search.report import Progress, study_summary
from sweep.run.search.space import Settings, check_conflicts, check_extremes, check_settings, point_config, where
from sweep.run.search.study import (
    FINISHED,
    JOURNAL_NAME,
    SearchStudy,
    check_budget,
    check_same_study,
    lost_trials,
    numbers_text,
    open_study,
    sampler_cost,
)
from sweep.run.session import RunSession
from sweep.run.store import config_columns, load_results
from sweep.trial.controllers import check_reaches
from sweep.trial.perturb import check_terrain
from sweep.trial.spec import TrialSpec, trial_config, trial_spec


@dataclass
class Point:
    """A study trial being evaluated: its cell and the trials of its seeds."""

    number: int
    cell: Cell  # its index is the trial's number
    tasks: list[Task]
    told: bool = False
    resumed: bool = False  # in flight since a stop (its seeds may all be stored: not a repeat of another point)


def plan_search(cfg: DictConfig, run_dir: Path, overrides: list[str]) -> tuple[dict[str, Any], Settings]:
    """(the plain trial config the points start from, the checked settings); ConfigError naming the key."""
    from sweep.trial.world import measure_body

    base = trial_config(cfg)
    spec = trial_spec(base)  # every fixed value is checked, even one that the search then replaces
    settings = check_settings(cfg, base)
    check_reaches([p.key for p in settings.params], spec.controller.name, "search.space")
    check_conflicts(list(overrides), settings.params)
    body_length_m = measure_body(spec.robot, spec.sim)  # joint and link names, URDF path: checked once
    check_terrain(spec.perturb, body_length_m)  # the floor's size needs the body length

    def floor(point: TrialSpec) -> None:
        check_terrain(point.perturb, body_length_m)  # at the base robot's body length (the space's keys keep it)

    check_extremes(base, settings.params, float(cfg.trial_timeout_s), floor)
    check_same_study(settings, run_dir, cfg)
    check_budget(settings, run_dir)
    return base, settings


def search_config(cfg: DictConfig, settings: Settings) -> dict:
    """The config to save as the run's config.yaml: ``cfg`` with, as its grid, the space's ends (analysis reads
    it as it reads a grid's axes)."""
    to_save = OmegaConf.to_container(cfg, resolve=True)
    axes = [Axis(p.key, tuple(p.axis_values())) for p in settings.params]
    to_save["grid"] = {"name": "search", "axes": nested_axes(axes)}
    return to_save


def search_point(base: dict[str, Any], number: int, values: dict[str, Any], seed_indices: range) -> Point:
    """Study trial ``number``: ``base`` with ``values`` set, as a cell and its trials (the grid's recipe of a trial's
    key, :func:`sweep.run.grid.cell_tasks`); ConfigError naming the trial if its cell is bad."""
    pcfg = point_config(base, values)
    try:
        spec = trial_spec(pcfg)
    except ConfigError as exc:  # every choice and int were checked; a float between whole steps, or a
        raise ConfigError(f"search trial {number} ({where(values)}): {exc}") from None  # relation, can fail
    text = cell_text(pcfg)
    cell = Cell(number, dict(values), pcfg, text.key, spec)
    return Point(number, cell, cell_tasks(cell, seed_indices, model_key(spec), text))


class SearchLoop:
    """The ask/tell loop of one run of a study, its trials run and stored by ``session``."""

    def __init__(self, session: RunSession, settings: Settings, base: dict[str, Any], study: SearchStudy) -> None:
        self.session = session
        self.settings = settings
        self.base = base
        self.study = study
        self.progress = Progress()
        self.dists = {p.key: p.distribution() for p in settings.params}
        self.rows = self._done_rows()  # trial key -> stored row, of every finished trial of the run
        trials = study.trials()
        self._check_journal_holds(trials)
        self.finished = sum(t.state in FINISHED for t in trials)
        self.in_flight = [t for t in trials if t.state == TrialState.RUNNING]

    def _done_rows(self) -> dict[str, dict]:
        store = self.session.store
        self._stored: dict[int, set[str]] = {}  # study trial number -> the cell keys of its stored rows
        if not store.stored_keys():
            return {}
        done = store.done_keys(retry_errors=bool(self.session.cfg.retry_errors))
        old = load_results(self.session.run_dir, on_damaged=None)
        for number, cell in zip(old["search_trial"], old["cell_key"], strict=True):
            self._stored.setdefault(int(number), set()).add(cell)
        self._first = old.iloc[0][["search_trial", "cell_key"]].to_dict()  # a stored point, to check its keys
        self._first_rows = old.loc[old["cell_key"] == self._first["cell_key"], ["trial_key", "cell_key", "seed_index"]]
        return {r["trial_key"]: r for r in old.to_dict("records") if r["trial_key"] in done}

    def _check_journal_holds(self, trials: list) -> None:
        """ConfigError naming the study trials whose rows are stored but whose records the journal lost (a journal
        cut short, or restored from an older copy): new points would be given their numbers. Then the first stored
        point is made again: other trial keys for its cell and seeds mean that a file its trials read was edited."""
        lost = lost_trials(trials, self._stored, self.dists)
        if lost:
            raise ConfigError(
                f"{self.session.run_dir / JOURNAL_NAME} has lost study trial(s) {numbers_text(lost)}, whose rows the "
                f"results hold ({len(trials)} trials in the journal): a resume would give their numbers to new "
                "points; run the study again into a new directory"
            )
        if self._stored:
            number = int(self._first["search_trial"])
            params = next(t.params for t in trials if t.number == number)
            stored = [(k, c, int(i)) for k, c, i in self._first_rows.itertuples(index=False)]
            check_same_inputs(self.point(number, params).tasks, stored, self.session.run_dir)

    def trials_to_run(self) -> int:
        """Trials (points x seeds) this run has left, for the progress bar."""
        return max(0, self.settings.budget - self.finished) * self.settings.seeds

    def run(self, bar, until: Callable[[float], bool] | None = None) -> None:
        """Complete the points in flight, then ask and run batches until the budget (or ``until``) is reached.

        A batch whose trials found no worker left ends the loop (its points stay in flight for a resume).
        """
        try:
            stranded = False
            seen = 0  # points of the history already given to ``until``
            while self.finished < self.settings.budget and not stranded:
                stranded = self.run_batch(self.next_batch(), bar)
                told, seen = self.progress.history[seen:], len(self.progress.history)
                if until is not None and any(until(v) for _, v, r in told if r == "stable"):
                    break
        finally:
            self.study.flush()  # a stop keeps what was told (a SIGKILL loses at most the batch's told values)

    def next_batch(self) -> list[Point]:
        """The points a stop left in flight (completed first, none asked again), or a new batch, in the journal
        before any of its trials runs."""
        if self.in_flight:
            batch = [p for p in (self.checked_point(t.number, t.params) for t in self.in_flight) if p]
            for p in batch:
                p.resumed = True
            self.progress.resumed += len(batch)
            self.in_flight = []
            return batch
        batch = []
        # batches start at multiples of search.batch, as in a run never stopped: a budget that cut one short moves
        # none of the later ones (a batch's points are asked with its earlier ones in flight, which TPE counts)
        asked = self.study.size
        for _ in range(min(self.settings.batch - asked % self.settings.batch, self.settings.budget - self.finished)):
            t0 = time.perf_counter()
            number, values = self.study.ask(self.dists)
            self.progress.asked_s += time.perf_counter() - t0
            p = self.checked_point(number, values)
            if p is not None:
                batch.append(p)
        self.study.flush()
        return batch

    def checked_point(self, number: int, values: dict[str, Any]) -> Point | None:
        """The point, or None if its config is refused: then it is told as failed, saying why in one line, and
        the study goes on (refused again at every resume, it would leave a run no resume completes)."""
        try:
            return self.point(number, values)
        except ConfigError as exc:
            self.refuse(number, str(exc))
            return None

    def refuse(self, number: int, why: str) -> None:
        """Tell trial ``number`` as a failed point whose config was refused (no trial ran)."""
        failed = FAILED_SPEED_BLS if self.settings.objective == "speed" else FAILED_COT
        attrs = {"cell_key": None, "speed_bls": None, "cost_of_transport": None, "seeds_up": 0, "result": "refused"}
        self.study.tell(number, failed, {**attrs, "error": why})
        self.progress.told += 1
        self.progress.history.append((number, failed, "refused"))
        self.finished += 1
        self.session.say(f"refused, told as failed (no trial ran): {why}")

    def point(self, number: int, values: dict[str, Any]) -> Point:
        """Study trial ``number`` as a cell of its values and one trial a seed; ConfigError if its cell is bad."""
        first = self.settings.seed_offset
        return search_point(self.base, number, values, range(first, first + self.settings.seeds))

    def run_batch(self, batch: list[Point], bar) -> bool:
        """Run the batch's missing trials (a trial two points share runs once) and tell each point when its seeds
        are all back; True if a trial found no worker left."""
        waiting: dict[str, list[Point]] = {}  # trial key -> the points waiting for it, the first owns its row
        todo: list[Task] = []
        for p in batch:
            missing = [t for t in p.tasks if t.key not in self.rows]
            bar.update(self.settings.seeds - len(missing))
            if not missing:
                self.progress.reused += not p.resumed
                self.tell(p)
            for t in missing:
                if t.key not in waiting:
                    todo.append(t)
                waiting.setdefault(t.key, []).append(p)
        stranded = False
        for row, stored in self.session.run([(t, waiting[t.key][0].cell) for t in todo], bar, search=True):
            if row.get("error_kind") == "infrastructure" and str(row.get("error")).startswith("not run"):
                stranded = True  # no worker was left (runner.lost_row): the point stays in flight
                continue
            self.rows[row["trial_key"]] = stored
            for p in waiting[row["trial_key"]]:
                if not p.told and all(t.key in self.rows for t in p.tasks):
                    self.tell(p)
        self.study.flush()
        self.finished += sum(p.told for p in batch)
        return stranded

    def tell(self, p: Point) -> None:
        """Tell the study point ``p``'s objective, from its seeds' rows."""
        out = objective([self.rows[t.key] for t in p.tasks], self.settings, self.session.limits)
        t0 = time.perf_counter()
        self.study.tell(p.number, out.value, out.attrs(p.cell.key))
        self.progress.told_s += time.perf_counter() - t0
        self.progress.told += 1
        self.progress.history.append((p.number, out.value, out.result))
        p.told = True


def run_search(
    cfg: DictConfig,
    run_dir: Path | str,
    overrides: list[str] = (),
    say: Callable[[str], None] | None = None,
    until: Callable[[float], bool] | None = None,
) -> dict:
    """Run (or continue) the study of ``cfg`` into ``run_dir``; return the run's summary, with ``search``.

    ``overrides`` are the command line's (a grid, or a fixed value for a searched key, is refused); ``say``
    prints a line for the user. ``until`` (the benchmark's): no batch is asked after one in which a stable
    point's told value satisfies it.
    """
    if search_name(cfg) == "none":
        raise ConfigError("search=none: run_search runs a study; run the grid with sweep.run.grid_run.run_grid")
    session = RunSession(cfg, run_dir, say)
    base, settings = plan_search(cfg, session.run_dir, list(overrides))
    cost = sampler_cost(settings)
    if cost is not None:
        session.say(cost)
    _, types_ = config_columns(base)
    with session.open(types_, search_config(cfg, settings)):
        loop = SearchLoop(session, settings, base, open_study(settings, session.run_dir, session.say))
        with session.progress(loop.trials_to_run()) as bar:
            loop.run(bar, until)
    summary = session.summary([p.key for p in settings.params])
    ran = session.stats["run"]
    summary.update(
        skipped=summary["trials"] - ran,
        retried=0,
        search=study_summary(loop.study, settings, loop.progress, session.wall_s, session.run_dir),
    )
    return summary
