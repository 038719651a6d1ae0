# pmleg: `make generate` writes generated/ from the default geometry; `make test`
# proves it. Both create the pinned virtual environment .venv when it is missing
# or older than requirements.lock.

PYTHON3 ?= python3
VENV := .venv
PY := $(VENV)/bin/python
GEOMETRY ?= geometry/default.toml
ROBOT ?= geometry/robot.toml
OUT ?= generated
export PYTHONHASHSEED := 0
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: all generate figures report test check bench accuracy firmware arm-vectors static fuzz fuzz-files simulate gait jump clean venv

all: generate

$(VENV)/.stamp: requirements.lock
	@test -x $(PY) || $(PYTHON3) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.lock
	@touch $@

venv: $(VENV)/.stamp

# Derive, write and verify (tests/verification.py) into a staging folder; only a
# verified result replaces $(OUT).
generate: $(VENV)/.stamp
	$(PY) -m derive generate --geometry $(GEOMETRY) --robot $(ROBOT) --out $(OUT)

# The workspace and singularity maps (generated/figures) and the derivation report
# (generated/DERIVATION.md) are part of generate.
figures: generate
report: generate

# Regenerate into a temporary folder and fail with a diff if generated/ is stale.
check: $(VENV)/.stamp
	@tmp=$$(mktemp -d) && trap 'rm -rf "$$tmp"' EXIT && \
	$(PY) -m derive generate --geometry geometry/default.toml --robot geometry/robot.toml --out "$$tmp/generated" --quiet --no-verify && \
	if diff -r -x firmware-report.md generated "$$tmp/generated" > "$$tmp/diff"; then \
	  echo "check: generated/ is up to date"; \
	else \
	  echo "check: generated/ is stale; run 'make generate' and commit:"; head -n 60 "$$tmp/diff"; exit 1; \
	fi
	@$(PY) -m derive docs --check

test: $(VENV)/.stamp check
	$(PY) -m pytest -q -n 2 tests

# The bench-only environment: SymForce (a baseline of make bench) and its pinned
# dependencies, made anew when missing or older than its lock; never in .venv.
BENCH_VENV := build/bench-venv
BENCH_LOCK := tests/bench-requirements.lock
$(BENCH_VENV)/.stamp: $(BENCH_LOCK)
	rm -rf $(BENCH_VENV) && $(PYTHON3) -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/python -m pip install --disable-pip-version-check -q --no-deps -r $(BENCH_LOCK)
	$(BENCH_VENV)/bin/python -m pip check --disable-pip-version-check -q
	@touch $@

# Instructions (callgrind) and ns per call against the hand-written C, CasADi's
# code of the leg written in CasADi and SymForce's of the IK; writes the README's
# table and fails when a goal reached regresses or the generated C exceeds its
# instruction ceilings (installs valgrind and Eigen's headers when missing).
bench: $(VENV)/.stamp $(BENCH_VENV)/.stamp
	$(PY) -m tests.bench

# Single vs double precision across the workspace (docs/accuracy.md) and the foot's
# accuracy against joint errors, parallel vs serial (docs/foot-accuracy.md).
accuracy: $(VENV)/.stamp
	$(PY) -m tests.accuracy > /dev/null
	$(PY) -m tests.foot_accuracy > /dev/null
	@echo "accuracy: docs/accuracy.md, docs/foot-accuracy.md written"

# The geometry and robot files under random and extreme values, longer than make test's
# share of it (tests/test_file_fuzz.py): FILE_FUZZ_CASES random edits of each file, then
# FILE_FUZZ_FULL random geometries drawn inside the rules through python -m derive generate.
FILE_FUZZ_CASES ?= 5000
FILE_FUZZ_FULL ?= 10
fuzz-files: $(VENV)/.stamp
	$(PY) -m tests.file_fuzz --cases $(FILE_FUZZ_CASES) --full $(FILE_FUZZ_FULL)

# The MuJoCo models against pmleg in full (the leg's statics and dynamics, the robot
# standing), with plots and a rendered picture: writes docs/simulation.md's figures
# and docs/simulation/, prints each simulation's real-time factor.
simulate: $(VENV)/.stamp
	MUJOCO_GL=egl $(PY) -m tests.simulate

# The report's robot trotting: python -m derive gait into build/gait, then the trot
# played on the MuJoCo robot; writes docs/gait.md and docs/gait/ (an animation).
gait: $(VENV)/.stamp
	$(PY) -m derive gait --robot $(ROBOT) --out build/gait
	MUJOCO_GL=egl $(PY) -m tests.gait_sim build/gait

# The report's jump (0.2 m squat, 0.5 m; the robot file's 9.9 kg) through the generated C into
# build/jump/, then played on the MuJoCo robot: writes docs/motor-sizing.md and
# docs/motor-sizing/jump.png.
jump: $(VENV)/.stamp
	$(PY) -m derive jump --robot $(ROBOT) --out build/jump
	$(PY) -m tests.jump_sim --jump build/jump

# Cross-build the float library for a Cortex-M4F (installs the Debian toolchains
# when missing), check size, stack and symbols, run the test vectors under
# qemu-arm; writes generated/firmware-report.md.
firmware: $(VENV)/.stamp
	$(PY) -m tests.firmware

# Only the test vectors under qemu-arm (part of make firmware; run by CI).
arm-vectors: $(VENV)/.stamp
	$(PY) -m tests.firmware --vectors-only

# cppcheck, no dynamic memory, no VLA, no recursion in the generated C.
static: $(VENV)/.stamp
	$(PY) -m tests.static_checks

# libFuzzer on every entry point, double and float, FUZZ_SECONDS each (default 30).
fuzz: $(VENV)/.stamp
	$(PY) -m tests.fuzz

clean:
	rm -rf build .pytest_cache
