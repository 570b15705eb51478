# Two entry points: `make quickstart` (the main job) and `make test`. Both set up what is missing.
# `make bench` times training against d3rlpy (scripts/bench_train.py --anchor d3rlpy).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
WORLD ?= configs/world/quickstart_6.yaml
DATA ?= data/quickstart_6
REPORT ?= reports/quickstart

# d3rlpy pins gymnasium 1.0.0, so it stays out of the venv: installed without its dependency
# resolution into build/d3rlpy with what it needs to import (the rest: torch, h5py, click,
# scikit-learn, tqdm come from the venv), and put on sys.path by the benchmark alone.
D3RLPY := build/d3rlpy
D3RLPY_STAMP := $(D3RLPY)/.installed
D3RLPY_PINS := d3rlpy==2.8.1 structlog==26.1.0 dataclasses-json==0.6.7 marshmallow==3.26.1 \
	typing-inspect==0.9.0 mypy-extensions==1.1.0 colorama==0.4.6 gym==0.26.2 cloudpickle==3.1.3 \
	gym-notices==0.1.0

.PHONY: quickstart test lint setup system-deps clean-venv bench

quickstart: $(STAMP)
	$(BIN)/activeview quickstart --world $(WORLD) --data $(DATA) --out $(REPORT)

test: $(STAMP) lint
	$(BIN)/pytest -n 2 --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check src tests scripts
	$(BIN)/hadolint Dockerfile

setup: $(STAMP)

bench: $(STAMP) $(D3RLPY_STAMP)
	$(BIN)/python scripts/bench_train.py --anchor d3rlpy --d3rlpy-path $(D3RLPY) \
		--variant fast-encoders --variant fast-encoders-bf16

$(D3RLPY_STAMP): Makefile | $(STAMP)
	rm -rf $(D3RLPY)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps \
		--target $(D3RLPY) $(D3RLPY_PINS)
	touch $(D3RLPY_STAMP)

system-deps:
	bash scripts/install_system_deps.sh

# The stamp is rebuilt whenever the pinned dependencies change.
$(STAMP): pyproject.toml scripts/install_system_deps.sh
	bash scripts/install_system_deps.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	# Bytecode at install time: PYTHONDONTWRITEBYTECODE would otherwise make every import recompile.
	$(BIN)/python -m compileall -q -j 2 $(VENV)/lib > /dev/null || true
	touch $(STAMP)

clean-venv:
	rm -rf $(VENV)
