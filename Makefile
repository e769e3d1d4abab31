# tactcli: `make reproduce` runs the study on the built-in simulator, `make test` the tests.
# Both create .venv and install tactcli into it first, so a fresh clone needs nothing else.

# PYTHON=python3.12 make ...: the Python .venv is built with (3.11 or newer). A .venv
# built by another Python is rebuilt, and so is one whose dependencies (pyproject.toml)
# changed.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
TACT   := $(VENV)/bin/tactcli
PYVER  := $(shell $(PYTHON) -c 'import sys; print("%d.%d.%d" % sys.version_info[:3])' 2>/dev/null)
STAMP  := $(VENV)/.installed-py$(PYVER)
VERSION_OF = $(shell $(1) -c 'import sys; print("%d.%d.%d" % sys.version_info[:3])' 2>/dev/null)

# RL=0: leave out the RL example's extra (stable-baselines3 and PyTorch, ~700 MB), and
# with it its one test. TORCH: the PyTorch release it installs (a CPU build here).
RL    ?= 1
TORCH ?= 2.13.0
RL_STAMP := $(VENV)/.installed-rl$(RL)-torch$(TORCH)-py$(PYVER)

# QUICK=1: a small grid and few trials, for smoke tests (under a minute).
ifeq ($(QUICK),1)
PIPELINE := pipelines/quick.toml
else
PIPELINE := pipelines/paper.toml
endif
# CONTOURS=N: contours per sweep cell (the paper's count is 5000; default 1500, see README).
SETTINGS := $(if $(CONTOURS),--set contours=$(CONTOURS))
# JOBS=N: run up to N independent stages at once (tactcli pipeline --jobs).
SETTINGS += $(if $(JOBS),--jobs $(JOBS))

.PHONY: install test lint reproduce benchmark clean distclean
.DELETE_ON_ERROR:

$(STAMP): pyproject.toml
	@test -n "$(PYVER)" || { echo "$(PYTHON) does not run; give PYTHON=/path/to/python3.11"; exit 2; }
	@if [ -x $(PY) ] && [ "$(call VERSION_OF,$(PY))" != "$(PYVER)" ]; then \
		echo "$(VENV) was built by another Python; rebuilding it with $(PYTHON) $(PYVER)"; \
		rm -rf $(VENV); fi
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	$(PY) -m compileall -q tactcli
	$(PY) -m tactcli.warm
	rm -f $(VENV)/.installed*
	touch $@

# The RL example's extra (stable-baselines3 and PyTorch, CPU build), for its one test:
# `make test` installs it, `make reproduce` does not need it.
$(RL_STAMP): $(STAMP)
	if [ "$(RL)" = 1 ]; then $(PY) -m pip install --quiet 'torch==$(TORCH)' && \
		$(PY) -m pip install --quiet -e '.[dev,rl]'; fi
	touch $@

install: $(STAMP)

# The tests run after the lint, so CI (.ci/run: make test) checks both; two workers
# (pytest-xdist), one a core. The kernels are compiled first if an edit made them stale
# (4 s when they are not): else every test's subprocess compiles its own. So is the
# bytecode (compileall): where PYTHONDONTWRITEBYTECODE is set, every process would
# compile tactcli's modules from source again (~0.2 s each).
test: lint $(RL_STAMP)
	$(PY) -m compileall -q tactcli
	$(PY) -m tactcli.warm
	$(PY) -m pytest -q -n 2

lint: $(STAMP)
	$(VENV)/bin/ruff check tactcli tests benchmarks examples
	$(VENV)/bin/ruff format --check tactcli tests benchmarks examples
	$(VENV)/bin/mypy tactcli

# The study, stage by stage (pipelines/*.toml): unchanged stages are skipped, and a re-run
# says why a stage ran again. The report lands in reports/REPORT.md.
reproduce: $(STAMP)
	$(PY) -m compileall -q tactcli
	$(TACT) pipeline $(PIPELINE) $(SETTINGS)

benchmark: $(STAMP)
	$(PY) benchmarks/bench_simulator.py
	$(PY) benchmarks/bench_calibrate.py
	$(PY) benchmarks/bench_train.py
	$(PY) benchmarks/bench_evaluate.py
	$(PY) benchmarks/bench_explore.py
	$(PY) benchmarks/bench_scaling.py

# clean: what the study wrote (data files, reports); distclean: also .venv and caches.
clean:
	rm -rf data/*.h5 data/*.csv data/*.partial data/*.lock data/*.blf data/quick reports

distclean: clean
	rm -rf $(VENV) tactcli.egg-info .pytest_cache .mypy_cache .ruff_cache
	find tactcli tests benchmarks -name __pycache__ -type d -prune -exec rm -rf {} +
