# limbsim: `make demo` runs the main job, `make test` the whole suite; both bootstrap .venv.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/demo

.PHONY: setup demo test lint bench validate docs clean

setup: $(STAMP)

# The venv is rebuilt from the pinned lock whenever the lock or the project metadata changes,
# and the built-in scenarios' kernels are compiled into numba's cache (limbsim warmup), so that
# no first run waits for them.
$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV) || python3 -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade "pip==24.3.1"
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	$(BIN)/limbsim warmup
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/limbsim demo --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check src tests examples benchmarks validation docs
	$(BIN)/mypy

test: lint
	$(BIN)/python -m pytest -n 2 --dist loadgroup tests

# ISA=avx2 compiles for Haswell (AVX2) on any x86-64 machine, into a JIT cache of its own.
BENCH_ENV := $(if $(filter avx2,$(ISA)),NUMBA_CPU_NAME=haswell NUMBA_CPU_FEATURES= NUMBA_CACHE_DIR=$(VENV)/numba-avx2,)
bench: $(STAMP)
	$(BENCH_ENV) $(BIN)/python benchmarks/run.py
	$(BENCH_ENV) $(BIN)/python benchmarks/sweep_fit.py

# docs/validation.md: every cross-check (OpenSim, MuJoCo, literature, seeds); fails on a violation.
validate: $(STAMP)
	$(BIN)/python -m validation --out docs/validation.md

# site/: the documentation (mkdocs.yml), warnings as errors; its reference pages and tutorial
# outputs are generated from the code at build time (docs/_hooks/generate.py).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

clean:
	rm -rf $(VENV) out site .pytest_cache .mypy_cache .ruff_cache
