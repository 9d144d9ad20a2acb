# The two quickstart commands: `make run` and `make test`. Both set everything up first
# (a .venv, torch pinned to the CPU build when none is installed, the project in editable mode)
# and do it once: the stamp file is remade only when pyproject.toml changes.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.torchgf-installed
TORCH  := torch==2.13.0
ARGS   ?=

.PHONY: setup run test bench clean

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

bench: setup
	$(PY) scripts/bench.py all --quick --json bench_results/all.json

clean:
	rm -rf outputs multirun dist build bench_results
