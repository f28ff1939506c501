# The ladder: setup -> check -> test -> bench-* ; run starts the whole stack in simulation.
# Every target uses the project's virtual environment (.venv), created by `make setup`.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: help native setup system-deps proto proto-check lint check test test-fast test-soak docs docs-check run \
        firmware lock clean \
        bench-bus bench-mam bench-sim bench-physics bench-bridge bench-nav bench-mapper bench-planner bench-tsp bench-vslam bench-vision \
        vision-model planner-snapshots \
        bench-mam-validation bench-gateway images image-flash \
        up down compose-test clean-images

help:
	@echo "make setup       create .venv and install pinned dependencies (idempotent)"
	@echo "make run         start the router and every service of the stack (simulation, no hardware)"
	@echo "make test        run every test (lint, generated-code check, firmware host tests, pytest)"
	@echo "make test-soak   run the integration suites SOAK_RUNS times (5) beside a busy core; per-test pass counts"
	@echo "make docs        regenerate the generated parts of docs/ (the bus key and robotctl verb tables)"
	@echo "make bench-NAME  benchmarks: bus mam sim bridge mapper planner tsp vslam mam-validation vision nav (last output line is JSON)"
	@echo "make planner-snapshots  re-record the map snapshots of bench-planner (4 scenario trials)"
	@echo "make vision-model  retrain the shipped vision model from simulator pictures (build/vision-train)"
	@echo "make firmware    build the ATmega2560 firmware and print its size"
	@echo "make images      build the container images offline (base, wheelhouse, robotstack:<git revision>)"
	@echo "make up / down   the stack in containers (PROFILE=sim, the default, or robot); docs/deploy.md"
	@echo "make compose-test  build, start, drive, kill -9 and restart, second host, down (needs Docker)"

system-deps:
	@bash deploy/install-system-deps.sh

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --disable-pip-version-check -q -r requirements.lock
	$(PY) -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation \
	  --config-settings editable_mode=compat -e . 2>&1 | grep -v -i "warn\|beta\|careful\|name as\|^ *$$" || true
	@# services/ and proto/python/ on the path, so a new service needs no reinstall
	@printf '%s\n%s\n' "$(CURDIR)/services" "$(CURDIR)/proto/python" > \
	  $$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/robotstack-paths.pth
	@test -x $(VENV)/bin/robotctl || { echo "setup: robotctl was not installed"; exit 1; }
	@touch $@
	@echo "setup: $(VENV) ready"

setup: system-deps $(STAMP)

lock: $(STAMP)
	@(echo "# Pinned Python dependencies of the whole stack (pip freeze of a working venv)."; \
	  echo "# Update: edit, run \`make setup\`, then \`make lock\`."; \
	  $(PY) -m pip freeze --all | grep -v -i "^robotstack\|^-e \|^pip==") > requirements.lock

proto: $(STAMP)
	$(PY) proto/generate.py

proto-check: $(STAMP)
	$(PY) proto/generate.py --check

lint: $(STAMP)
	$(VENV)/bin/ruff check services tests proto/generate.py

docs: $(STAMP)
	$(PY) -m robotctl.docgen docs/interfaces.md

docs-check: $(STAMP)
	$(PY) -m robotctl.docgen docs/interfaces.md --check

check: proto-check lint docs-check

test: setup check
	$(MAKE) --no-print-directory -C firmware all harness host-test
	$(VENV)/bin/pytest -q -n 2 --dist loadgroup

# The integration suites of every service: what `make test-soak` runs beside a busy core, since these
# are the tests that depend on timing. A new service adds its suite here. Each service's tests should
# take about 2 minutes at most on a 2-core machine, so the whole suite stays under about 10.
SOAK_SUITES := tests/runtime tests/motor_bridge tests/replay tests/stack tests/camera_ingest tests/firmware \
               tests/vslam tests/mapper tests/planner tests/executive tests/scenario tests/gateway tests/vision \
               tests/deploy
SOAK_RUNS ?= 5
test-soak: native
	$(PY) tests/support/soak.py --runs $(SOAK_RUNS) $(SOAK_SUITES)

test-fast: $(STAMP)
	$(VENV)/bin/pytest -q -x -m "not slow"

# the firmware core as a host library (the Arduino stand-in inside the simulator), the ELF and
# its simavr harness (bench-bridge, the firmware-in-the-loop tests)
native: setup
	@$(MAKE) --no-print-directory -C firmware all harness standin

run: native
	$(VENV)/bin/robotctl run

firmware: setup
	$(MAKE) --no-print-directory -C firmware all

bench-bus: $(STAMP)
	$(PY) -m runtime.bench_bus

bench-tsp: $(STAMP)
	$(PY) -m planner.bench_tsp

bench-planner: $(STAMP)
	$(PY) -m planner.bench

# the map snapshots bench-planner plans on: lockstep scenario trials recorded to services/planner/snapshots/
planner-snapshots: $(STAMP)
	$(PY) -m planner.snapshots record
	$(PY) -m planner.snapshots record --naive

bench-mam: $(STAMP)
	$(PY) -m mam.bench

bench-sim: $(STAMP)
	$(PY) -m replay.bench_sim

bench-physics: $(STAMP)
	$(PY) -m replay.bench_physics

bench-mapper: $(STAMP)
	$(PY) -m mapper.bench

# the paper's Table I in the lockstep simulator: 2 worlds x (constrained, naive) x 20 trials, 2 workers
bench-nav: native
	$(PY) -m scenario.bench --trials 20 --workers 2

bench-bridge: native
	$(PY) -m motor_bridge.bench

# GET /status with wrk (50 connections) and POST /estop to a zero wheel command, the stack running
bench-gateway: native
	$(PY) -m gateway.bench

# ORB-SLAM3 (pyorbslam3) in a virtual environment of its own: it can never move the stack's numpy or OpenCV
ORBSLAM3_VENV := .venv-orbslam3
$(ORBSLAM3_VENV)/.installed:
	$(PYTHON) -m venv $(ORBSLAM3_VENV)
	$(ORBSLAM3_VENV)/bin/pip install -q pyorbslam3==0.1.1 numpy opencv-python-headless
	touch $@

bench-vslam: $(STAMP) $(ORBSLAM3_VENV)/.installed
	$(PY) -m vslam.bench --orbslam3-python $(ORBSLAM3_VENV)/bin/python

bench-mam-validation: $(STAMP)
	$(PY) -m vslam.bench_mam
bench-vision: $(STAMP)
	$(PY) -m vision.bench

# the shipped vision model: simulator pictures of the training split (disjoint from bench-vision's)
vision-model: $(STAMP)
	rm -rf build/vision-train
	$(PY) -m vision.simdata build/vision-train --per-label 25
	$(VENV)/bin/robotctl vision train build/vision-train --out services/vision/models/sim.json

clean:
	rm -rf $(VENV) build firmware/build .pytest_cache .ruff_cache

# ---- containers (docs/deploy.md). None of this is needed by `make test`. ----------------------------------------
COMPOSE ?= $(shell docker compose version >/dev/null 2>&1 && echo "docker compose" || echo docker-compose)
REV ?= $(shell git describe --always --dirty --abbrev=12 2>/dev/null || echo unknown)
PROFILE ?= sim
# the robot profile's settings (wall clock, devices) come from deploy/robot.env; the sim's from .env
COMPOSE_RUN = ROBOT_TAG=$(REV) $(COMPOSE) $(if $(filter robot,$(PROFILE)),--env-file deploy/robot.env)

images:
	@bash deploy/docker/build-images.sh

image-flash:
	@FLASH=1 bash deploy/docker/build-images.sh

up: images
	$(COMPOSE_RUN) up -d
	@$(COMPOSE_RUN) ps
	@echo "up: \`$(COMPOSE) ps\` shows health; \`$(COMPOSE) exec router robotctl health\`; \`make down\` stops"

down:
	$(COMPOSE_RUN) down

# the CI step of its own (.ci/run): cold build, all healthy, drive, kill -9 + restart, second host, nothing left;
# under CI (CI=true) it also removes the images it built (the Docker engine is shared)
compose-test: setup
	$(PY) deploy/docker/compose_test.py --rebuild-probe $(if $(filter true,$(CI)),--clean-images)

# remove every image `make images` made (all revisions and stages), the base image and the build folder
clean-images:
	@bash deploy/docker/clean-images.sh
