# desim-uav: two commands do everything from a fresh machine.
#   make demo   create .venv, install, compare the baselines (greedy fed the FA, and blind) on the paper scenario
#   make test   create or refresh .venv and run the whole suite
#   make figures  regenerate every paper figure and table at the quick profile into out/figures (wall time: docs/REPRODUCTION.md)
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
STAMP  := $(VENV)/.installed
# torch first and pinned: the CPU wheel of 2.13.0 is on this machine's disk; a bare
# `torch` would make pip pull a multi-GB CUDA build.
TORCH  ?= torch==2.13.0
DEMO_OUT ?= out/demo
FIGURES_OUT ?= out/figures
FIGURES_PROFILE ?= quick

.PHONY: demo test venv lint bench figures clean

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(PY) setup.cfg pyproject.toml
	$(PIP) install --quiet --disable-pip-version-check $(TORCH)
	$(PIP) install --quiet --disable-pip-version-check -e ".[dev,rl,ray]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/desim-uav compare --scenario paper --policies random,tdma,greedy-blind,greedy,genie \
		--replications 5 --slots 5000 --seed 0 --out $(DEMO_OUT)

test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadgroup -q

lint: $(STAMP)
	$(VENV)/bin/ruff check desim_uav desim_cli policies analysis tests benchmarks paper_figures
	$(VENV)/bin/lint-imports --config setup.cfg

# every agent trained first on two worker processes (one per core), then the scripts
figures: $(STAMP)
	$(VENV)/bin/desim-uav figures --profile $(FIGURES_PROFILE) --out $(FIGURES_OUT) --jobs 2

bench: $(STAMP)
	$(PY) benchmarks/run_matrix.py

clean:
	rm -rf $(VENV) out .pytest_cache
