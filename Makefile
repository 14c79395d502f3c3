# fvfviz: everything a fresh machine with only python3 needs, in two commands (make demo, make test).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.fvfviz-installed
FIGURE_DIR ?= figures

.PHONY: setup demo test test-core lint docs bench clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	@touch $(STAMP)

setup: $(STAMP)

## Run the main job on the embedded default mesh and write a figure to $(FIGURE_DIR)/.
demo: $(STAMP)
	$(BIN)/fvfviz demo --output-dir $(FIGURE_DIR)

## The whole test suite (unit tests, gallery scripts, plugin and explorer tests).
test: $(STAMP)
	$(BIN)/python -m pytest

## fvfviz.core's tests with numpy and scipy alone, as under ParaView's own Python (a venv of its own).
test-core:
	@test -x .venv-core/bin/python || $(PYTHON) -m venv .venv-core
	.venv-core/bin/python -m pip install --quiet "numpy>=1.24,<3" "scipy>=1.10,<2" "pytest>=8,<10" "hypothesis>=6.100,<7"
	.venv-core/bin/python -m pytest -q -p no:cacheprovider

lint: $(STAMP)
	$(BIN)/ruff check fvfviz tests gallery benchmarks filters docs
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py --meshes sphere5 sphere6 sphere7 torus200k --real
	$(BIN)/python benchmarks/batch.py --meshes 16

clean:
	rm -rf $(VENV) .venv-core build dist *.egg-info $(FIGURE_DIR)

## The documentation site (gallery scripts are executed), warnings as errors.
MATHJAX := docs/_build/mathjax/node_modules/mathjax/es5/tex-svg.js

docs: $(STAMP)
	@test -f $(MATHJAX) || ! command -v npm >/dev/null || \
	  npm install --silent --no-audit --no-fund --prefix docs/_build/mathjax mathjax@3 >/dev/null
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html
