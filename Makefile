# Two entry points: `make quickstart` (the main job) and `make test`. Both set up what is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
WORLD ?= configs/world/quickstart.yaml
DATA ?= data/quickstart
REPORT ?= reports/quickstart

.PHONY: quickstart test lint setup system-deps clean-venv

quickstart: $(STAMP)
	$(BIN)/activeview quickstart --world $(WORLD) --data $(DATA) --out $(REPORT)

test: $(STAMP) lint
	$(BIN)/pytest -n 2 --dist loadfile

lint: $(STAMP)
	$(BIN)/ruff check src tests scripts
	$(BIN)/hadolint Dockerfile

setup: $(STAMP)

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
