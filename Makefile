# dpcbf — generate → build → run. `make help` lists the targets.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.stamp-install
LIB    := build/libdpcbf.so
GEN    := generated/manifest.json
CODEGEN_SRC := $(wildcard codegen/*.py codegen/csrc/*.c codegen/csrc/*.h)
GEN_C  := $(wildcard generated/*.c generated/*.h)
OUT    := out

.PHONY: help venv generate build test test-fast sim bench lint check-generated clean
.DEFAULT_GOAL := help

help:  ## list targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | awk -F'\t' '{printf "  %-16s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[codegen,sims,bench,dev,eval]"
	@touch $@

venv: $(STAMP)  ## create .venv and install the package with all extras

$(GEN): $(CODEGEN_SRC) $(STAMP)
	$(PY) -m codegen
	@touch $@

generate: $(STAMP)  ## emit C sources + manifest into generated/ (python -m codegen)
	$(PY) -m codegen

$(LIB): $(GEN) $(GEN_C) $(STAMP)
	$(PY) -m runtime.native.build

build: $(LIB)  ## compile generated/ into build/libdpcbf.so (gcc -O3 -fPIC)

test: $(LIB)  ## run the test suite
	$(PY) -m pytest -q

test-fast: $(LIB)  ## the suite without the slow tier (IPOPT statistics, full rebuilds): the edit loop
	$(PY) -m pytest -q -m "not slow"

sim: $(LIB)  ## Simulations 1 and 2 with/without the CBF (+ a stress case): figures, metrics.json under out/
	$(PY) -m sims.mobile --out $(OUT)/mobile/cbf
	$(PY) -m sims.mobile --no-cbf --out $(OUT)/mobile/nocbf
	$(PY) -m sims.mobile --scenario sims/mobile/headon.json --out $(OUT)/mobile/headon_stress
	$(PY) -m sims.mobile --scenario sims/mobile/headon_latched.json --out $(OUT)/mobile/headon_latched
	$(PY) -m sims.franka --out $(OUT)/franka/cbf
	$(PY) -m sims.franka --no-cbf --out $(OUT)/franka/nocbf
	$(PY) -m sims.summary $(OUT)

bench: $(LIB)  ## benchmarks: writes out/bench/bench.json and a table
	$(PY) -m bench --out $(OUT)/bench

lint: $(STAMP)  ## ruff check
	$(PY) -m ruff check codegen runtime sims tests bench

check-generated: $(STAMP)  ## regenerate into a temp folder and fail on any difference from generated/
	@tmp=$$(mktemp -d) && $(PY) -m codegen --out $$tmp >/dev/null && \
	  diff -r $$tmp generated >/dev/null && echo "generated/ is up to date" && rm -rf $$tmp || \
	  { echo "generated/ differs from what codegen emits now: run 'make generate' and commit"; \
	    diff -rq $$tmp generated; rm -rf $$tmp; exit 1; }

clean:  ## remove build outputs and run outputs (keeps .venv and generated/)
	rm -rf build $(OUT) .pytest_cache .ruff_cache
