"""The Optuna study of a search run: its journal file, its sampler, its identity, asked and told by trial number.

The study lives in ``<run>/search.journal``: Optuna's :class:`~optuna.storages.JournalStorage` over a
:class:`BatchedJournal`, which buffers the logs appended and writes them to Optuna's
:class:`~optuna.storages.journal.JournalFileBackend` (one fsynced append) when the run flushes it, once a batch.
Only Optuna's public API is used (``study.ask``, ``study.tell``, the storage and backend interfaces), so that
an Optuna upgrade cannot break a study.

The journal holds the trials, not the sampler's random state, so beside it ``<run>/search.sampler`` keeps the
sampler (pickled, as Optuna's "Saving/Resuming Study" recipe restores one) each time asked points are flushed. A
resume restores it when it was saved at the journal's number of trials: a study stopped and resumed (SIGKILL,
Ctrl-C, or a budget raised) then proposes the points of one run uninterrupted (with the batches :mod:`.loop`
says). Otherwise (a stop between the two writes, a journal's torn line, another Optuna, a run from before) the
sampler is seeded from (search.seed, the trials in the study), said in one line: the resumed points are then
deterministic given where the study stopped, but not those of an uninterrupted study.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import warnings
from collections.abc import Callable, Collection, Iterator
from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig, OmegaConf
from optuna.storages import JournalStorage
from optuna.storages.journal import BaseJournalBackend, JournalFileBackend, JournalFileOpenLock
from optuna.trial import FrozenTrial, TrialState

from sweep.config.errors import ConfigError
from sweep.config.identity import HARNESS_VERSION
from sweep.run.checks import check_same_config, saved_search
from sweep.run.search.space import Settings, parse_space
from sweep.run.store import CONFIG_NAME
from sweep.trial.spec import trial_config

JOURNAL_NAME = "search.journal"
"""The study's Optuna journal, in the run directory (``optuna-dashboard <run>/search.journal`` reads it)."""
LOCK_SUFFIX = ".lock"
"""Beside the journal while :class:`~optuna.storages.journal.JournalFileOpenLock` holds it (an append)."""
TORN_SUFFIX = ".torn"
"""Beside the journal: the lines cut short that a resume found at its end (kept, never deleted)."""
SAMPLER_NAME = "search.sampler"
"""The sampler's state beside the journal: a pickle of (what it is, the pickled sampler), rewritten atomically."""
STUDY_NAME = "search"
TPE_STARTUP = 10
"""Random points before TPE builds its model (Optuna's default)."""
TPE_CHEAP_POINTS = 1500
"""Study trials up to which TPE's own time a point stays within 5 % of a study trial (the lowest crossing
``python -m bench.journal`` found, docs/results/bench.md): Optuna rebuilds its Parzen estimators over every
finished trial at each ask, so its time grows with the trials, and no setting bounds it (CMA-ES and random do not
grow so)."""
IDENTITY = ("name", "space", "seed", "objective", "speed_floor_bls", "seeds", "seed_offset")
"""What a study is: resuming it with another of these is refused (budget and batch may change)."""
FINISHED = (TrialState.COMPLETE, TrialState.FAIL)
CONSTRAINT = "feasibility"
"""The trial's one constraint: how far its point is outside the robot's envelope (objective.violation), 0 inside."""
CONSTRAINED = ("tpe",)
"""Samplers told the constraint (Optuna's CMA-ES ignores one, with a warning a trial; random search has no use for
it): the others rank by the penalty objective.objective tells."""


class BatchedJournal(BaseJournalBackend):
    """Optuna's journal file, the logs appended kept in memory until :meth:`flush` appends them all (one fsync).

    Optuna's own file backend fsyncs every append: about six a point (its creation, each parameter, its value),
    some ms each, more than the TPE model costs. The storage reads the buffered logs back as if written (the
    sampler sees them). A process killed, even by SIGKILL, loses the logs since the last flush: the run flushes
    a batch's points once asked, before any of their trials runs, and their values once the batch is told, so
    a resume finds at worst points in flight, which it completes from their stored rows (none runs again). A
    line cut short by a machine that stopped mid-flush is cut off when the journal is opened (:func:`cut_torn_tail`,
    :attr:`torn` its bytes).
    """

    def __init__(self, path: Path | str) -> None:
        self.torn = cut_torn_tail(Path(path))  # the run lock makes this the only writer
        self._file = JournalFileBackend(str(path), lock_obj=JournalFileOpenLock(str(path)))
        self._in_file = read_journal(Path(path), lambda: sum(1 for _ in self._file.read_logs(0)))
        self._pending: list[str] = []  # JSON lines, as the file will hold them

    def read_logs(self, log_number_from: int) -> Iterator[dict[str, Any]]:
        if log_number_from < self._in_file:
            yield from self._file.read_logs(log_number_from)
        for line in self._pending[max(0, log_number_from - self._in_file) :]:
            yield json.loads(line)  # a fresh copy, as read from the file

    def append_logs(self, logs: list[dict[str, Any]]) -> None:
        self._pending.extend(json.dumps(log, separators=(",", ":")) for log in logs)

    def flush(self) -> None:
        """Append the buffered logs to the journal file, made durable (fsync)."""
        if self._pending:
            self._file.append_logs([json.loads(line) for line in self._pending])
            self._in_file += len(self._pending)
            self._pending = []


def cut_torn_tail(path: Path) -> int:
    """Cut off the journal's last line if a write was cut short (no newline: the machine stopped mid-append) and
    keep it in ``<journal>.torn``; return its length in bytes (0 if none).

    Optuna's reader skips such a line, but the next append would join it to a new one and make both unreadable.
    What it held is lost like the lines after the last flush: a resume completes or asks those points again.
    """
    data = path.read_bytes() if path.is_file() else b""
    if not data or data.endswith(b"\n"):
        return 0
    keep = data.rfind(b"\n") + 1
    with open(f"{path}{TORN_SUFFIX}", "ab") as kept:
        kept.write(data[keep:] + b"\n")
        os.fsync(kept.fileno())
    with open(path, "rb+") as f:
        f.truncate(keep)
        os.fsync(f.fileno())
    return len(data) - keep


CREATE_TRIAL = 4
"""The op code of Optuna's journal record that creates a trial (``JournalOperation.CREATE_TRIAL``): the trial's
number is how many came before it in the study."""


def journal_damage(path: Path) -> ConfigError | None:
    """The refusal of a journal with a line that is not a record before its end (damaged inside the file: Optuna's
    reader stops there with a JSONDecodeError), naming the line and the study trials from it on; None if every
    line but a torn last one (:func:`cut_torn_tail`) reads."""
    lines = path.read_bytes().split(b"\n")[:-1]  # what follows the last newline is a torn tail, not damage
    created, bad = 0, None
    for n, line in enumerate(lines, 1):
        try:
            log = json.loads(line)
        except ValueError:
            bad = bad or (n, created)
            continue
        if isinstance(log, dict) and log.get("op_code") == CREATE_TRIAL:
            created += 1
    if bad is None:
        return None
    n, first = bad
    return ConfigError(
        f"{path}: line {n} of {len(lines)} is not a journal record (damaged inside the file, not at its end): "
        f"Optuna cannot read the study past it, so its trials from number {first} on ({created - first} created "
        "after it) and what was told of earlier ones after it are lost from the journal; the results keep their "
        "rows: run the study again into a new directory"
    )


def read_journal(path: Path, read: Callable[[], Any]) -> Any:
    """``read()`` of the journal at ``path``; a line damaged inside it refused (:func:`journal_damage`) instead of
    Optuna's JSONDecodeError."""
    try:
        return read()
    except ValueError:  # json.JSONDecodeError, or Optuna's "Invalid log format."
        damage = journal_damage(path)
        if damage is None:
            raise
        raise damage from None


def lost_trials(trials: list[FrozenTrial], stored: dict[int, set[str]], keys: Collection[str]) -> list[int]:
    """The study trial numbers whose rows the results hold (``stored``: number -> the cell keys of its rows) but
    the journal does not, in order: a number it has no trial of, a trial in flight without all its ``keys``' values,
    or one told of another cell. A resume would give those numbers to new points: two rows for one number."""
    held = {t.number: t for t in trials}
    lost = []
    for number, cells in sorted(stored.items()):
        t = held.get(number)
        told = None if t is None else (t.user_attrs.get("result") or {}).get("cell_key")
        if t is None or not set(keys) <= set(t.params) or (t.state in FINISHED and cells != {told}):
            lost.append(number)
    return lost


def numbers_text(numbers: list[int]) -> str:
    """``0-3, 7`` for [0, 1, 2, 3, 7]."""
    runs: list[list[int]] = []
    for n in numbers:
        if runs and n == runs[-1][-1] + 1:
            runs[-1].append(n)
        else:
            runs.append([n])
    return ", ".join(f"{r[0]}-{r[-1]}" if len(r) > 1 else str(r[0]) for r in runs)


def journal_storage(run_dir: Path, say: Callable[[str], None]) -> tuple[JournalStorage, BatchedJournal]:
    """(storage, journal) of the run's study: Optuna's journal in one file of the run directory."""
    path = run_dir / JOURNAL_NAME
    # The run lock (sweep.run.store.run_lock) makes this process the study's only writer: a lock file left by a
    # process that was killed while appending is stale, and would make every append wait for its grace period.
    Path(f"{path}{LOCK_SUFFIX}").unlink(missing_ok=True)
    journal = BatchedJournal(path)
    if journal.torn:
        say(
            f"{path} ended in a line cut short ({journal.torn} bytes, kept in {path}{TORN_SUFFIX}): the points "
            "it told are completed again"
        )
    return JournalStorage(journal), journal


def load_study(run_dir: Path | str) -> optuna.Study:
    """The study of a search run, for reading (reports, benchmarks); FileNotFoundError without a journal."""
    path = Path(run_dir) / JOURNAL_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no study in {run_dir}: no {JOURNAL_NAME} (is it a run of `python -m sweep search=`?)")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    backend = JournalFileBackend(str(path), lock_obj=JournalFileOpenLock(str(path)))
    return read_journal(path, lambda: optuna.load_study(study_name=STUDY_NAME, storage=JournalStorage(backend)))


def sampler_seed(seed: int, trials: int) -> int:
    """The sampler's seed: ``seed`` for a new study; for a resumed one whose saved sampler cannot be restored, a seed
    of its own from ``trials`` already in the study, so that it does not draw again the random points it drew
    before the stop and a resume from the same journal asks the same points."""
    if trials == 0:
        return seed
    return int.from_bytes(hashlib.sha256(f"{seed}/{trials}".encode()).digest()[:4], "big") & 0x7FFFFFFF


def make_sampler(name: str, seed: int) -> optuna.samplers.BaseSampler:
    """The sampler ``search.name`` names, seeded."""
    if name == "tpe":
        # multivariate: one model of all the keys (the optimum lies along a ridge of omega_swing and the gains);
        # constant liar: points in flight count as bad, so a batch spreads out instead of asking one point twice;
        # it reads each trial's constraint (SearchStudy.tell): an infeasible point is ranked by its violation
        return optuna.samplers.TPESampler(
            seed=seed,
            multivariate=True,
            constant_liar=True,
            n_startup_trials=TPE_STARTUP,
        )
    if name == "cmaes":  # Optuna's CMA-ES reads no constraint: it ranks by the penalty objective.objective tells
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=seed)


def sampler_cost(settings: Settings) -> str | None:
    """A line for the user, before the first trial, when the study's sampler will cost more than 5 % of a trial
    (TPE beyond :data:`TPE_CHEAP_POINTS` points); None otherwise."""
    if settings.name != "tpe" or settings.budget <= TPE_CHEAP_POINTS:
        return None
    return (
        f"search.budget={settings.budget}: TPE's own time a point grows with the points it has seen (Optuna "
        f"models every finished trial at each ask): beyond about {TPE_CHEAP_POINTS:,} points it can cost more than "
        "5 % of a study trial, and more with every point; for a long study search=cmaes (or search=random) "
        "stays within 5 % at 10^4 points"
    )


def sampler_identity(settings: Settings, trials: int) -> dict[str, Any]:
    """What a saved sampler state must say to be restored: the sampler, the seed, the trials it has seen, Optuna."""
    return {"sampler": settings.name, "seed": settings.seed, "trials": trials, "optuna": optuna.__version__}


def save_sampler(sampler: optuna.samplers.BaseSampler, path: Path, identity: dict[str, Any]) -> None:
    """Write ``(identity, pickled sampler)`` to ``path`` atomically and durably (a stop mid-write keeps the last)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    with open(tmp, "wb") as f:
        pickle.dump((identity, pickle.dumps(sampler)), f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def restore_sampler(path: Path, identity: dict[str, Any]) -> tuple[optuna.samplers.BaseSampler | None, str]:
    """(the sampler saved in ``path`` if its identity is ``identity``, else None; why not, for the user)."""
    if not path.is_file():
        return None, f"no {path.name} beside the journal (a study of an older harness)"
    try:
        with open(path, "rb") as f:
            saved, blob = pickle.load(f)  # plain data and bytes: no Optuna class is loaded before the check
    except (OSError, EOFError, ValueError, TypeError, pickle.UnpicklingError) as exc:
        return None, f"{path} is unreadable ({type(exc).__name__}: {exc})"
    for key, value in identity.items():
        if not isinstance(saved, dict) or saved.get(key) != value:
            found = saved.get(key) if isinstance(saved, dict) else None
            if key == "trials":
                return None, f"{path} was saved at {found} trials, the study holds {value}"
            return None, f"{path} was saved with {key} {found!r}, this run has {value!r}"
    return pickle.loads(blob), ""


class SearchStudy:
    """The run's study, asked and told by trial number; its journal (and sampler state) flushed when the run says."""

    def __init__(
        self, study: optuna.Study, storage: JournalStorage, journal: BatchedJournal, settings: Settings, run_dir: Path
    ) -> None:
        self.study = study
        self._storage = storage
        self._journal = journal
        self._study_id = storage.get_study_id_from_name(STUDY_NAME)
        self._settings = settings
        self._sampler_path = run_dir / SAMPLER_NAME
        # trials in the study, counted as asked (the run's lock makes this the only writer): listing them at every
        # batch would cost time in proportion to the trials
        self.size = len(self.trials())
        self._saved_at = self.size  # trials when the sampler state on disk was saved (or restored)

    def ask(self, distributions: dict[str, Any]) -> tuple[int, dict[str, Any]]:
        """A new point: (its trial number, its values)."""
        trial = self.study.ask(distributions)
        self.size += 1
        return trial.number, trial.params

    def tell(self, number: int, value: float, result: dict[str, Any]) -> None:
        """Finish trial ``number`` with ``value``; ``result`` becomes its user attribute ``result`` (one journal
        line: what ``make optimize-report`` plots) and, for a sampler of :data:`CONSTRAINED`, its ``violation`` (0 if
        none) the trial's constraint :data:`CONSTRAINT` (Optuna's ``Trial.set_constraint``: > 0 infeasible, which
        TPE and ``best_trial`` honour). A trial in flight since a stop is told as one asked now."""
        trial_id = self._storage.get_trial_id_from_study_id_trial_number(self._study_id, number)
        self._storage.set_trial_user_attr(trial_id, "result", result)
        if self._settings.name in CONSTRAINED:
            optuna.trial.Trial(self.study, trial_id).set_constraint(CONSTRAINT, float(result.get("violation") or 0.0))
        self.study.tell(number, value)

    def flush(self) -> None:
        """Make what was asked and told durable in the journal file, then, if points were asked since it was last
        saved, the sampler's state (:data:`SAMPLER_NAME`: a resume continues from it)."""
        self._journal.flush()
        if self.size != self._saved_at:
            save_sampler(self.study.sampler, self._sampler_path, sampler_identity(self._settings, self.size))
            self._saved_at = self.size

    def trials(self) -> list[FrozenTrial]:
        return self.study.get_trials(deepcopy=False)


def open_study(settings: Settings, run_dir: Path, say: Callable[[str], None]) -> SearchStudy:
    """The run's study, created with its identity or loaded and checked against it; ConfigError naming the key.

    A loaded study gets back the sampler saved beside its journal (:data:`SAMPLER_NAME`), or, said with ``say``
    (as is a journal's last line cut short, :func:`cut_torn_tail`), a sampler seeded by :func:`sampler_seed`."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    storage, journal = journal_storage(run_dir, say)
    names = [s.study_name for s in optuna.study.get_all_study_summaries(storage)]
    trials = 0
    if STUDY_NAME in names:
        loaded = optuna.load_study(study_name=STUDY_NAME, storage=storage)
        differ(loaded.user_attrs.get("identity", {}), settings.identity(), run_dir)
        trials = len(loaded.get_trials(deepcopy=False))
    sampler = None
    if trials:
        path = run_dir / SAMPLER_NAME
        sampler, why = restore_sampler(path, sampler_identity(settings, trials))
        if sampler is None:
            held = f"{trials} trial{'s' if trials != 1 else ''}"
            say(
                f"{why}: the sampler is seeded from (search.seed, {held}), so the points asked now are not those an "
                "uninterrupted study would ask"
            )
    study = optuna.create_study(
        study_name=STUDY_NAME,
        storage=storage,
        sampler=make_sampler(settings.name, sampler_seed(settings.seed, trials)) if sampler is None else sampler,
        direction=settings.direction,
        load_if_exists=True,
    )
    if STUDY_NAME not in names:
        study.set_user_attr("identity", settings.identity())
        study.set_user_attr("harness_version", HARNESS_VERSION)
    journal.flush()
    return SearchStudy(study, storage, journal, settings, run_dir)


def check_budget(settings: Settings, run_dir: Path) -> None:
    """A resume whose search.budget is below the trials its study holds is refused (a budget counts the study's
    trials over all its runs; none can be taken back); reads the journal, writes nothing."""
    path = run_dir / JOURNAL_NAME
    if not path.is_file():
        return
    try:
        trials = load_study(run_dir).get_trials(deepcopy=False)
    except KeyError:  # a journal without the study (a run stopped before its first flush)
        return
    if settings.budget >= len(trials):
        return
    finished = sum(t.state in FINISHED for t in trials)
    flight = len(trials) - finished
    held = f"{finished} finished" + (f", {flight} in flight" if flight else "")
    raise ConfigError(
        f"search.budget={settings.budget} is below the {len(trials)} trials the study in {run_dir} holds ({held}): "
        f"the budget counts the study's trials over all its runs; resume with search.budget>={len(trials)} "
        f"(search.budget={len(trials)} {'completes' if flight else 'reports'} it, a larger one asks more points)"
    )


def check_same_study(settings: Settings, run_dir: Path, cfg: DictConfig) -> None:
    """Resuming a study with another space, seed, objective or seeds (or other fixed values) is refused."""
    saved = saved_search(run_dir)
    if saved is None:
        return
    old_cfg = OmegaConf.load(run_dir / CONFIG_NAME)
    differ(identity_of(old_cfg, saved), settings.identity(), run_dir)
    check_same_config(cfg, [p.key for p in settings.params], run_dir)


def identity_of(old_cfg: DictConfig, saved: dict) -> dict:
    """The identity (:data:`IDENTITY`) of the study saved in a run's config.yaml, as Settings.identity says it."""
    base = trial_config(old_cfg)
    params = parse_space(saved.get("space") or {}, base)
    return {
        "name": saved.get("name"),
        "space": {p.key: p.described() for p in params},
        "seed": saved.get("seed"),
        "objective": saved.get("objective"),
        "speed_floor_bls": saved.get("speed_floor_bls") if saved.get("objective") == "cot" else None,
        "seeds": old_cfg.get("seeds"),
        "seed_offset": old_cfg.get("seed_offset") or None,
    }


def _shown(v: Any) -> str:
    return json.dumps(v, separators=(", ", ": "))


def differ(old: dict, new: dict, run_dir: Path) -> None:
    """ConfigError naming the first key of :data:`IDENTITY` in which the study ``new`` is not ``old``."""
    for key in IDENTITY:
        if old.get(key) == new.get(key):
            continue
        name = key if key in ("seeds", "seed_offset") else f"search.{key}"
        if key == "space":
            a, b = old.get(key) or {}, new.get(key) or {}
            keys = [k for k in [*a, *(k for k in b if k not in a)] if a.get(k) != b.get(k)]
            what = "; ".join(
                f"{k}: {_shown(a[k]) if k in a else 'not searched'} there, {_shown(b[k]) if k in b else 'not searched'}"
                " now"
                for k in keys[:2]
            )
            if not keys:  # the same keys in another order: another study's parameters' order
                what = f"order {', '.join(a)} there, {', '.join(b)} now"
        else:
            what = f"{old.get(key)!r} there, {new.get(key)!r} now"
        raise ConfigError(
            f"{name} differs from the study in {run_dir} ({what}); resume it with the settings it was started "
            "with, or run into a new directory"
        )
