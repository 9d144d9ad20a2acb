# The two quickstart commands: `make run` and `make test`. Both set everything up first
# (a .venv, torch pinned to the CPU build when none is installed, the project in editable mode)
# and do it once: the stamp file is remade only when pyproject.toml changes.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.torchgf-installed
TORCH  := torch==2.13.0
ARGS   ?=

.PHONY: setup run test docs bench clean

setup: $(STAMP)

$(PY):
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(PY)
	@$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install "$(TORCH)"
	$(PY) -m pip install -e ".[dev]"
	@touch $(STAMP)

run: setup
	$(VENV)/bin/torchgf $(ARGS)

test: setup
	$(PY) -m pytest -q $(ARGS)

# The documentation (docs/_build/html), warnings as errors; the gallery's examples run in the build.
DOCS_STAMP := $(VENV)/.torchgf-docs-installed

$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install -e ".[docs]"
	@touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	MPLBACKEND=Agg $(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

bench: setup
	$(PY) scripts/bench.py all --quick --json bench_results/all.json

clean:
	rm -rf outputs multirun dist build bench_results docs/_build docs/api docs/auto_examples docs/sg_execution_times.rst
