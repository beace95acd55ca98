"""The study's journal (sweep/run/search/study.py): logs buffered until a flush, read back as if written."""

from __future__ import annotations

import optuna
import pytest
from optuna.distributions import FloatDistribution
from optuna.storages import JournalStorage
from optuna.storages.journal import JournalFileBackend

from sweep.config.errors import ConfigError
from sweep.run.search.study import STUDY_NAME, BatchedJournal, load_study, lost_trials, numbers_text

SPACE = {"x": FloatDistribution(-2.0, 2.0), "y": FloatDistribution(0.1, 10.0, log=True)}


def _points(storage, n: int, flush=lambda: None, every: int = 3) -> list[dict]:
    """n points of a seeded TPE study on ``storage``, told (x - 1)^2 + log y, flushed every ``every``."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name="s", storage=storage, sampler=optuna.samplers.TPESampler(seed=3, n_startup_trials=4)
    )
    out = []
    for i in range(n):
        trial = study.ask(SPACE)
        study.tell(trial.number, (trial.params["x"] - 1) ** 2 + trial.params["y"])
        out.append(trial.params)
        if i % every == every - 1:
            flush()
    flush()
    return out


def _reader(path) -> optuna.Study:
    return optuna.load_study(study_name="s", storage=JournalStorage(JournalFileBackend(str(path))))


def test_buffered_logs_propose_the_same_points_as_optunas_own_file_backend(tmp_path):
    own = _points(JournalStorage(JournalFileBackend(str(tmp_path / "own.journal"))), 10)
    journal = BatchedJournal(tmp_path / "batched.journal")
    batched = _points(JournalStorage(journal), 10, journal.flush)
    assert batched == own
    assert [t.params for t in _reader(tmp_path / "batched.journal").get_trials()] == own


def test_nothing_reaches_the_file_before_a_flush_and_a_reopened_journal_continues_it(tmp_path):
    path = tmp_path / "search.journal"
    journal = BatchedJournal(path)
    storage = JournalStorage(journal)
    study = optuna.create_study(study_name="s", storage=storage)
    trial = study.ask(SPACE)
    study.tell(trial.number, 1.0)
    assert path.stat().st_size == 0  # buffered: a killed process leaves nothing half-told
    assert len(study.get_trials()) == 1  # but the storage reads it back
    journal.flush()
    assert [t.state.name for t in _reader(path).get_trials()] == ["COMPLETE"]
    again = BatchedJournal(path)  # a resume: the file's logs first, then those appended now
    study = optuna.load_study(study_name="s", storage=JournalStorage(again))
    study.tell(study.ask(SPACE).number, 2.0)
    again.flush()
    assert [t.value for t in _reader(path).get_trials()] == pytest.approx([1.0, 2.0])


def test_a_last_line_cut_short_is_kept_aside_and_the_journal_goes_on_readable(tmp_path):
    path = tmp_path / "search.journal"
    journal = BatchedJournal(path)
    study = optuna.create_study(study_name="s", storage=JournalStorage(journal))
    for value in (1.0, 2.0):
        study.tell(study.ask(SPACE).number, value)
    journal.flush()
    whole = path.read_bytes()
    torn = whole[:-25]  # the machine stopped mid-append: the last line (the second value) cut short
    path.write_bytes(torn)
    again = BatchedJournal(path)
    assert again.torn == len(torn) - (torn.rfind(b"\n") + 1) > 0
    assert path.read_bytes().endswith(b"\n") and (tmp_path / "search.journal.torn").is_file()
    study = optuna.load_study(study_name="s", storage=JournalStorage(again))
    assert [t.state.name for t in study.get_trials()] == ["COMPLETE", "RUNNING"]  # in flight: a resume tells it
    study.tell(1, 2.0)
    study.tell(study.ask(SPACE).number, 3.0)
    again.flush()
    assert [t.value for t in _reader(path).get_trials()] == pytest.approx([1.0, 2.0, 3.0])  # no line joined


def _damaged_study(tmp_path, cut):
    """A study of three told points in ``tmp_path/search.journal``, its bytes then changed by ``cut``."""
    path = tmp_path / "search.journal"
    journal = BatchedJournal(path)
    study = optuna.create_study(study_name=STUDY_NAME, storage=JournalStorage(journal))
    for value in (1.0, 2.0, 3.0):
        study.tell(study.ask(SPACE).number, value)
    journal.flush()
    path.write_bytes(cut(path.read_bytes()))
    return path


def test_a_journal_damaged_inside_is_refused_naming_the_line_not_a_json_traceback(tmp_path):
    def cut_inside(data: bytes) -> bytes:  # bytes lost inside line 6, the lines after it intact
        lines = data.split(b"\n")
        lines[5] = lines[5][: len(lines[5]) // 2]
        return b"\n".join(lines)

    path = _damaged_study(tmp_path, cut_inside)
    total = path.read_bytes().count(b"\n")
    for read in (lambda: load_study(tmp_path), lambda: BatchedJournal(path)):  # the reports' reader and a resume's
        with pytest.raises(ConfigError, match=rf"line 6 of {total} is not a journal record .* from number \d+ on"):
            read()


def test_trials_whose_records_were_lost_are_named_and_none_is_numbered_twice(tmp_path):
    _damaged_study(tmp_path, lambda data: data[: data.index(b'"op_code":4', 400)])  # cut before trial 1
    trials = load_study(tmp_path).get_trials()  # the torn tail is skipped: trial 0 only
    assert [t.number for t in trials] == [0]
    stored = {0: {"a"}, 1: {"b"}, 2: {"c"}}  # the results hold rows of all three
    trials[0].set_user_attr("result", {"cell_key": "a"})
    assert lost_trials(trials, stored, SPACE) == [1, 2] and numbers_text([1, 2, 5]) == "1-2, 5"
    assert lost_trials(trials, {0: {"z"}}, SPACE) == [0]  # told of another cell than its rows'
