# Two commands set everything up on a fresh machine with Python >= 3.11 and pip:
#   make reproduce   the paper's whole protocol (venv, install, run, figures)  -> runs/paper
#   make test        lint, then the test suite (the kernels it needs compiled first, in parallel)
#   make test-fast   the same without the slow tests: a green answer in a few minutes
# Needs make and Python >= 3.11 with its venv module (Debian/Ubuntu: apt install make python3-venv).
# After either, the commands are in .venv/bin: `. .venv/bin/activate`, or call .venv/bin/anticipate
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: reproduce quick test test-fast docs bench clean

$(BIN)/pip:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# one stamp per set of extras: reproducing installs the package alone (numpy, numba, matplotlib,
# scipy), the tests add their tools and every optional library, the docs their site generator
$(VENV)/.installed: pyproject.toml | $(BIN)/pip
	$(BIN)/pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/pip
	$(BIN)/pip install --quiet -e ".[test,gym]"
	touch $@ $(VENV)/.installed

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/pip
	$(BIN)/pip install --quiet -e ".[docs]"
	touch $@ $(VENV)/.installed

# reproduce compiles the kernel variants it needs (its architectures, both lane modes) itself,
# in parallel, before its first run
reproduce: $(VENV)/.installed
	$(BIN)/anticipate reproduce --scale paper --out runs/paper

quick: $(VENV)/.installed
	$(BIN)/anticipate reproduce --scale quick --out runs/quick

# the variants the suite runs most, compiled up front in parallel: every architecture's target
# kernels, and AAA's and the reactive baseline's area and tracking kernels (the few others,
# float64 and the sampled-table model, compile on first use)
test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests scripts examples
	$(BIN)/anticipate compile
	$(BIN)/anticipate compile --archs aaa,reactive --tasks area,tracking
	$(BIN)/python -m pytest -q --durations=25

# the fast lane: every test but those marked slow (whole studies, evolutions, subprocesses)
# or compiles (kernel variants of their own); tests/conftest.py says which
test-fast: $(VENV)/.installed-test
	$(BIN)/ruff check src tests scripts examples
	$(BIN)/anticipate compile
	$(BIN)/anticipate compile --archs aaa,reactive --tasks area,tracking
	$(BIN)/python -m pytest -q -m "not slow and not compiles" --durations=15

# the documentation site from docs/ (mkdocs.yml); --strict: a broken link or reference fails
docs: $(VENV)/.installed-docs
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

bench: $(VENV)/.installed
	$(BIN)/python scripts/bench.py

clean:
	rm -rf $(VENV) runs/quick site
