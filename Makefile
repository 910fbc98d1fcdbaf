# aerialmanip-cg: derivation -> generated C -> compiled core -> applications.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup codegen build run test bench lint clean

$(STAMP): pyproject.toml setup.py generated/amcg_model.c generated/amcg_model.h $(wildcard aerialmanip_cg/_native/*)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

setup: $(STAMP)

## Regenerate generated/ from derive/ (deterministic; commit the result).
codegen: $(STAMP)
	$(BIN)/python -m derive.codegen

## Recompile the core after a change to generated/ or aerialmanip_cg/_native/.
build: setup
	$(BIN)/python -m pip install --quiet --no-deps -e .

## The main job: the default scenario, figures and summary in out/default.
run: setup
	$(BIN)/aerialmanip-cg simulate scenarios/default.toml --out out/default

## The test suite.
test: setup
	$(BIN)/python -m pytest -q

bench: setup
	$(BIN)/python benchmarks/bench_core.py

lint: setup
	$(BIN)/ruff check .

clean:
	rm -rf build out *.egg-info aerialmanip_cg/*.so
