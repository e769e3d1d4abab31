# tactcli: `make reproduce` runs the study on the built-in simulator, `make test` the tests.
# Both create .venv and install tactcli into it first, so a fresh clone needs nothing else.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
TACT   := $(VENV)/bin/tactcli
STAMP  := $(VENV)/.installed

# QUICK=1: a small grid and few trials, for smoke tests (about a minute).
ifeq ($(QUICK),1)
OUT       := data/quick
GRID      := --angle-step 30 --n-angles 12
EVAL_OPTS := --trials 1000
else
OUT       := data
GRID      :=
EVAL_OPTS :=
endif

.PHONY: install test lint reproduce benchmark clean
.DELETE_ON_ERROR:

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

install: $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check tactcli tests benchmarks
	$(VENV)/bin/ruff format --check tactcli tests benchmarks
	$(VENV)/bin/mypy tactcli

# The study, stage by stage; Make skips a stage whose inputs are older than its output.
$(OUT)/train.h5: $(STAMP)
	mkdir -p $(OUT)
	$(TACT) collect --out $@ --seed 1 $(GRID) --force

$(OUT)/test.h5: $(STAMP)
	mkdir -p $(OUT)
	$(TACT) collect --out $@ --seed 2 $(GRID) --force

$(OUT)/model.h5: $(OUT)/train.h5 $(OUT)/test.h5
	$(TACT) train $(OUT)/train.h5 --test $(OUT)/test.h5 --out $@ --force

$(OUT)/evaluation.h5: $(OUT)/model.h5 $(OUT)/test.h5
	$(TACT) evaluate $(OUT)/test.h5 --model $(OUT)/model.h5 --out $@ \
		--csv $(OUT)/evaluation.csv $(EVAL_OPTS) --force

reproduce: $(OUT)/evaluation.h5

benchmark: $(STAMP)
	$(PY) benchmarks/bench_simulator.py
	$(PY) benchmarks/bench_train.py
	$(PY) benchmarks/bench_evaluate.py

clean:
	rm -rf data/*.h5 data/*.csv data/quick
