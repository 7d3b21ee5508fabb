# dpcbf — generate → build → run. `make help` lists the targets.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.stamp-install
# Two artifacts (codegen/registry.py), each with its own sources, manifest and library:
#   core:   codegen/*.py (not franka.py, reference.py) + codegen/csrc  ->  generated/         ->  build/libdpcbf.so
#   franka: codegen/franka.py, exact.py + runtime/robots/urdf.py (+ the generator) ->  generated/franka/  ->  build/libdpcbf_franka.so
GEN_CORE   := generated/manifest.json
GEN_FRANKA := generated/franka/manifest.json
CODEGEN_SRC := $(wildcard codegen/*.py codegen/csrc/*.c codegen/csrc/*.h)
CORE_SRC   := $(filter-out codegen/franka.py codegen/exact.py codegen/reference.py,$(CODEGEN_SRC))
FRANKA_SRC := codegen/franka.py codegen/exact.py runtime/robots/urdf.py codegen/__init__.py codegen/config.py \
              codegen/emit.py codegen/registry.py
OUT    := out

.PHONY: help venv generate generate-core build build-core test test-fast sim bench eval eval-quick franka-suite lint check-generated clean
.DEFAULT_GOAL := help

help:  ## list targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | awk -F'\t' '{printf "  %-16s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[codegen,sims,bench,dev,eval]"
	@touch $@

venv: $(STAMP)  ## create .venv and install the package with all extras

# Per-artifact staleness: an edit of the core's sources regenerates only the core, and the Franka model's only it.
$(GEN_CORE): $(CORE_SRC) $(STAMP)
	$(PY) -m codegen --artifact core
	@touch $@

$(GEN_FRANKA): $(FRANKA_SRC) $(STAMP)
	$(PY) -m codegen --artifact franka
	@touch $@

generate: $(STAMP)  ## emit C sources + manifests of every artifact into generated/ (python -m codegen)
	$(PY) -m codegen

generate-core: $(STAMP)  ## emit the core artifact only (needs no robot package)
	$(PY) -m codegen --artifact core

# Always runs the builder: it checks each library against its build stamp (size, sha256, manifest hash, flags)
# and recompiles only a missing, damaged or stale one, so a truncated library is repaired, never "up to date".
build: $(GEN_CORE) $(GEN_FRANKA) $(STAMP)  ## compile generated/ into build/libdpcbf.so and build/libdpcbf_franka.so
	$(PY) -m runtime.native.build

build-core: $(GEN_CORE) $(STAMP)  ## compile the core library only (the Franka artifact is not needed)
	$(PY) -m runtime.native.build --artifact core

test: build  ## run the test suite
	$(PY) -m pytest -q

test-fast: build  ## the suite without the slow tier (IPOPT statistics, full rebuilds): the edit loop
	$(PY) -m pytest -q -m "not slow"

sim: build  ## Simulations 1 and 2 with/without the CBF (+ a stress case): figures, metrics.json under out/
	$(PY) -m sims.mobile --out $(OUT)/mobile/cbf
	$(PY) -m sims.mobile --scenario sims/mobile/paper.json --out $(OUT)/mobile/paper
	$(PY) -m sims.mobile --no-cbf --out $(OUT)/mobile/nocbf
	$(PY) -m sims.mobile --scenario sims/mobile/headon.json --out $(OUT)/mobile/headon_stress
	$(PY) -m sims.mobile --scenario sims/mobile/headon_latched.json --out $(OUT)/mobile/headon_latched
	$(PY) -m sims.franka --gif --out $(OUT)/franka/cbf
	$(PY) -m sims.franka --no-cbf --out $(OUT)/franka/nocbf
	$(PY) -m sims.franka --scenario sims/franka/moving.json --gif --out $(OUT)/franka/moving
	$(PY) -m sims.franka --scenario sims/franka/moving.json --no-cbf --out $(OUT)/franka/moving_nocbf
	$(PY) -m sims.franka --scenario sims/franka/arc.json --out $(OUT)/franka/arc
	$(PY) -m sims.franka --scenario sims/franka/two_cubes.json --out $(OUT)/franka/two_cubes
	$(PY) -m sims.franka --scenario sims/franka/tight.json --out $(OUT)/franka/tight
	$(PY) -m sims.franka --scenario sims/franka/tight_backup.json --out $(OUT)/franka/tight_backup
	$(PY) -m sims.summary $(OUT)

bench: build  ## benchmarks: writes out/bench/bench.json and a table
	$(PY) -m bench --out $(OUT)/bench

eval: franka-suite  ## issue 11: DP-CBF vs baselines x velocity noise, 500 random 2D scenes + the Franka suite (Dask): out/eval/report.md
	$(PY) -m sims.eval --out $(OUT)/eval --franka-suite $(OUT)/franka_suite

# --resume: a rerun computes only the (seed, variant) runs that are missing or failed
franka-suite: build  ## issues 11/15: 120 random Simulation 2 scenes x (shipped, eq. 36, paper, sphere HOCBF, C3BF, min-scaling HOCBF, no CBF; shipped and HOCBF at 20 % velocity noise), every body refereed (Dask): out/franka_suite/summary.md
	$(PY) -m sims.franka.suite --seeds 0-119 --variants shipped nocbf distance_hocbf paper eq36 c3bf min_scaling_hocbf \
	  --noise 0.2 --noise-for shipped distance_hocbf \
	  --subset paper=40 eq36=40 c3bf=40 min_scaling_hocbf=20 shipped@0.2=40 distance_hocbf@0.2=40 \
	  --resume --out $(OUT)/franka_suite

eval-quick: build-core  ## the CI set of the evaluation (4 scenes, 3 noise levels, <= 3 min on 2 cores): out/eval-quick/report.md
	$(PY) -m sims.eval --quick --out $(OUT)/eval-quick

lint: $(STAMP)  ## ruff check, then mypy (strict on runtime/)
	$(PY) -m ruff check codegen runtime sims tests bench
	$(PY) -m mypy runtime

check-generated: $(STAMP)  ## regenerate into a temp folder and fail on any difference from generated/
	@tmp=$$(mktemp -d) && $(PY) -m codegen --out $$tmp >/dev/null && \
	  diff -r $$tmp generated >/dev/null && echo "generated/ is up to date" && rm -rf $$tmp || \
	  { echo "generated/ differs from what codegen emits now: run 'make generate' and commit"; \
	    diff -rq $$tmp generated; rm -rf $$tmp; exit 1; }

clean:  ## remove build outputs and run outputs (keeps .venv and generated/)
	rm -rf build $(OUT) .pytest_cache .ruff_cache
