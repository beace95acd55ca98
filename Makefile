# Every target sets up a local virtual environment on first use (.venv, the project installed editable).
# make sweep           run the default grid, then draw its heatmap
# make test            lint (ruff, import contract) and the quick tests: every test not marked slow (a few minutes)
# make test-all        lint and every test, the slow ones too: whole sweeps, the virtual Bittle end to end, CLIs
# make test-calibration  the calibration recovering a hidden model from the virtual Bittle's records (minutes)
# make heatmap|best|plots|video [RUN=outputs/<date>/<time>]   analyse a run (default outputs/latest)
# make cpg-plots [GAIT=trot]                                  oscillator time series and limit cycle
# make replay PORT=/dev/ttyUSB0 [RUN=...]                     replay a run's best gait on a Bittle
# make virtual [ARGS="--board nyboard --report r.json"]        a virtual Bittle on a pty (python -m bittle.virtual)
# make robust [RUN=...] the robustness suite on a run's best config (conf/robust/<robot>.yaml)
# make bench           speed of the harness against bare PyBullet
# make optimize-report [RUN=...] [ARGS="--grid <grid run>"]    what a search run found (python -m sweep search=tpe)
# make report [RUN=...] [ARGS=--render]                       one self-contained HTML page of a run: <run>/report.html
# make bench-delivery  the Bittle's CPG streamed vs played on the board as a skill, each board, next to Petoi's trF
# make bench-search    trials TPE, CMA-ES and random need to reach 95 % of the grid's best (long: docs/results/search.md)
# make docs            the documentation site into docs/_build/html (Sphinx, MyST; warnings are errors)

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
RUN ?= outputs/latest
GAIT ?= trot
ARGS ?=
# pytest-xdist workers for make test / test-all, whole test files to a worker (0: one process, no workers)
TEST_WORKERS ?= 2
TEST_PAR := -n $(TEST_WORKERS) --dist loadfile

.PHONY: install sweep test test-all test-calibration lint format heatmap best robust plots video cpg-plots replay virtual bench optimize-report report bench-search bench-delivery docs clean

install: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

sweep: $(STAMP)
	$(PY) -m sweep $(ARGS)
	$(PY) -m analysis.heatmap outputs/latest

test: $(STAMP) lint
	$(PY) -m pytest -m "not slow" $(TEST_PAR) $(ARGS)

test-all: $(STAMP) lint
	$(PY) -m pytest $(TEST_PAR) $(ARGS)

test-calibration: $(STAMP)
	CALIBRATION_TEST=1 $(PY) -m pytest tests/test_calibrate.py -k hidden_model -s $(ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/lint-imports --no-cache

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

heatmap: $(STAMP)
	$(PY) -m analysis.heatmap $(RUN) $(ARGS)

best: $(STAMP)
	$(PY) -m analysis.best $(RUN) $(ARGS)

robust: $(STAMP)
	$(PY) -m analysis.robust $(RUN) $(ARGS)

plots: $(STAMP)
	$(PY) -m analysis.plots $(RUN) $(ARGS)

video: $(STAMP)
	$(PY) -m analysis.video $(RUN) $(ARGS)

cpg-plots: $(STAMP)
	$(PY) -m analysis.cpg_plots --gait $(GAIT) $(ARGS)

replay: $(STAMP)
	@test -n "$(PORT)" || { echo "make replay needs PORT=<serial port>, e.g. PORT=/dev/ttyUSB0 ($(PY) -m bittle replay --list-ports lists them)"; exit 2; }
	$(PY) -m bittle replay $(RUN)/best.yaml --port $(PORT) $(ARGS)

virtual: $(STAMP)
	$(PY) -m bittle.virtual $(ARGS)

bench: $(STAMP)
	$(PY) -m bench $(ARGS)

optimize-report: $(STAMP)
	$(PY) -m analysis.optimize_report $(RUN) $(ARGS)

report: $(STAMP)
	$(PY) -m analysis.report $(RUN) $(ARGS)

bench-search: $(STAMP)
	$(PY) -m bench.search $(ARGS)

bench-delivery: $(STAMP)
	$(PY) -m bench.delivery $(ARGS)

docs: $(STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
