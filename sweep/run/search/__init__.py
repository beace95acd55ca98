"""Search beyond the grid: an Optuna study over config keys, run by the sweep's runner into the sweep's store.

``python -m sweep search=tpe|cmaes|random search.budget=N [search.seed=S] [seeds=K]``. Each study trial is a
point of ``search.space``: the run's config with those keys set (:func:`sweep.run.grid.set_value`), checked as a
cell (:func:`sweep.trial.spec.trial_spec`), run with ``seeds`` seeds (:mod:`sweep.config.identity` keys and seeds) by
:class:`sweep.run.runner.TrialRunner` on loky or Dask and stored as ordinary rows with its number in
``search_trial``. So heatmaps, ``make best``, ``best.yaml`` and the replay read a study as they read a grid.
Bad input is refused, one line naming the key, before any trial.

One module a job: :mod:`.space` (the search group and its space checked), :mod:`.study` (the Optuna study, its
sampler and its journal file), :mod:`.objective` (a point's value from its rows), :mod:`.loop` (the ask/tell
batches run through the session, the resume of points in flight), :mod:`.report` (the study's summary).
"""

from sweep.run.checks import check_run_kind, search_name
from sweep.run.search.loop import run_search
from sweep.run.search.objective import FAILED_COT, FAILED_SPEED_BLS, Outcome, objective
from sweep.run.search.report import format_search
from sweep.run.search.space import Param, Settings, parse_space
from sweep.run.search.study import JOURNAL_NAME, STUDY_NAME, load_study

__all__ = [
    "FAILED_COT",
    "FAILED_SPEED_BLS",
    "JOURNAL_NAME",
    "STUDY_NAME",
    "Outcome",
    "Param",
    "Settings",
    "check_run_kind",
    "format_search",
    "load_study",
    "objective",
    "parse_space",
    "run_search",
    "search_name",
]
