# The README's two commands: `make rollout` (main job) and `make test` (test suite).
# Each creates or updates its own virtual environment in .venv first.
# `make test` runs, in order: ruff check, ruff format --check, mypy on the whole package, the
# import contract (lint-imports, configured in pyproject.toml) and pytest with every tier
# (markers unit, sim, acceptance; see tests/conftest.py). ARGS goes to pytest, e.g.
# `make test ARGS="-m unit"` for the fast loop (no physics) or
# `make test ARGS="-m acceptance --controller-config my.json"` for a retuned config.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: rollout test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,baselines]'
	touch $(STAMP)

rollout: $(STAMP)
	$(VENV)/bin/ca-biped rollout $(ARGS)

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy src/ca_biped
	$(VENV)/bin/lint-imports --no-cache
	$(PY) -m pytest -q $(ARGS)

lint: $(STAMP)
	$(PY) -m ruff check --fix .
	$(PY) -m ruff format .

# Every performance figure as a ratio to bare mj_step (`make bench ARGS=--quick`: smoke run).
bench: $(STAMP)
	$(VENV)/bin/ca-biped bench $(ARGS)

clean:
	rm -rf $(VENV) build dist src/*.egg-info
