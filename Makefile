# HOME-lab: `make demo` and `make test` work on a fresh clone (Python >= 3.11 on PATH).
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.setup-stamp
EXTRAS ?= dev

.PHONY: setup test test-fast lint format typecheck bench demo clean

setup: $(STAMP)

# Reinstalls only when pyproject.toml changes. torch is pinned in pyproject.toml (CPU build).
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(EXTRAS)]'
	touch $(STAMP)

test: setup
	$(PY) -m pytest -q tests

test-fast: setup
	$(PY) -m pytest -q -m "not slow" tests

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: setup
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

typecheck: setup
	$(VENV)/bin/mypy

bench: setup
	$(PY) -m bench

demo: setup
	$(PY) -m home_lab.demo

clean:
	rm -rf outputs multirun runs data_cache .pytest_cache
