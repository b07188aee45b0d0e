# limbsim: `make demo` runs the main job, `make test` the whole suite; both bootstrap .venv.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/demo

.PHONY: setup demo test lint bench validate clean

setup: $(STAMP)

# The venv is rebuilt from the pinned lock whenever the lock or the project metadata changes.
$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade "pip==24.3.1"
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/limbsim demo --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check src tests examples benchmarks validation
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest -n 2 tests

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/sweep_fit.py

# docs/validation.md: every cross-check (OpenSim, MuJoCo, literature, seeds); fails on a violation.
validate: $(STAMP)
	$(BIN)/python -m validation --out docs/validation.md

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache
