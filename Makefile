# Two commands set everything up on a fresh machine with Python >= 3.11 and pip:
#   make reproduce   the paper's whole protocol (venv, install, run, figures)  -> runs/paper
#   make test        lint, then the test suite (the kernels it needs compiled first, in parallel)
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: reproduce quick test docs bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test,gym,docs]"
	touch $(STAMP)

# reproduce compiles the kernel variants it needs (its architectures, both lane modes) itself,
# in parallel, before its first run
reproduce: $(STAMP)
	$(BIN)/anticipate reproduce --scale paper --out runs/paper

quick: $(STAMP)
	$(BIN)/anticipate reproduce --scale quick --out runs/quick

# the variants the suite runs most, compiled up front in parallel: every architecture's target
# kernels, and AAA's and the reactive baseline's area and tracking kernels (the few others,
# float64 and the sampled-table model, compile on first use)
test: $(STAMP)
	$(BIN)/ruff check src tests scripts examples
	$(BIN)/anticipate compile
	$(BIN)/anticipate compile --archs aaa,reactive --tasks area,tracking
	$(BIN)/python -m pytest -q

# the documentation site from docs/ (mkdocs.yml); --strict: a broken link or reference fails
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

bench: $(STAMP)
	$(BIN)/python scripts/bench.py

clean:
	rm -rf $(VENV) runs/quick site
