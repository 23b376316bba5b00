# Two commands set everything up on a fresh machine with Python >= 3.11 and pip:
#   make reproduce   the paper's whole protocol (venv, install, run, figures)  -> runs/paper
#   make test        lint, then the test suite (kernels compiled first, in parallel)
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: reproduce quick test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test,gym]"
	touch $(STAMP)

reproduce: $(STAMP)
	$(BIN)/anticipate compile
	$(BIN)/anticipate reproduce --scale paper --out runs/paper

quick: $(STAMP)
	$(BIN)/anticipate compile
	$(BIN)/anticipate reproduce --scale quick --out runs/quick

test: $(STAMP)
	$(BIN)/ruff check src tests scripts examples
	$(BIN)/anticipate compile
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python scripts/bench.py

clean:
	rm -rf $(VENV) runs/quick
