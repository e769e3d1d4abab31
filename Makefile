# tactcli: `make reproduce` runs the study on the built-in simulator, `make test` the tests.
# Both create .venv and install tactcli into it first, so a fresh clone needs nothing else.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
TACT   := $(VENV)/bin/tactcli
STAMP  := $(VENV)/.installed

# QUICK=1: a small grid and few trials, for smoke tests (under a minute).
ifeq ($(QUICK),1)
PIPELINE := pipelines/quick.toml
else
PIPELINE := pipelines/paper.toml
endif
# CONTOURS=N: contours per sweep cell (the paper's count is 5000; default 1500, see README).
SETTINGS := $(if $(CONTOURS),--set contours=$(CONTOURS))

.PHONY: install test lint reproduce benchmark clean
.DELETE_ON_ERROR:

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

install: $(STAMP)

# The tests run after the lint, so CI (.ci/run: make test) checks both.
test: lint
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check tactcli tests benchmarks
	$(VENV)/bin/ruff format --check tactcli tests benchmarks
	$(VENV)/bin/mypy tactcli

# The study, stage by stage (pipelines/*.toml): unchanged stages are skipped, and a re-run
# says why a stage ran again. The report lands in reports/REPORT.md.
reproduce: $(STAMP)
	$(TACT) pipeline $(PIPELINE) $(SETTINGS)

benchmark: $(STAMP)
	$(PY) benchmarks/bench_simulator.py
	$(PY) benchmarks/bench_train.py
	$(PY) benchmarks/bench_evaluate.py
	$(PY) benchmarks/bench_explore.py
	$(PY) benchmarks/bench_scaling.py

clean:
	rm -rf data/*.h5 data/*.csv data/quick reports
