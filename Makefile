# Two commands for a new user: `make mission` and `make test`. Both bootstrap the venv (from
# PyPI, pinned in requirements.txt) and the colcon build when they are missing or stale.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.requirements-installed
BUILD_STAMP := install/.built
SOURCES := $(shell find src -name '*.py' -o -name 'package.xml' -o -name 'setup.cfg' -o -name '*.c' \
    -o -name 'README.md' | sort) \
    $(wildcard config/*.yaml) $(shell find interfaces -type f | sort)
ENV := source scripts/env.sh &&
WORLD ?= config/default_world.yaml
PARAMS ?= config/mission.yaml
MISSION_ARGS ?=
VIEW ?=

.PHONY: venv build mission test test-unit test-node test-system bench bench-nmpc bench-recorder bench-paper bench-campaign bench-scale bench-orbit bench-graph bench-stall stress clean

venv: $(STAMP)
$(STAMP): requirements.txt
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	touch $@

# interfaces/ (tf2_msgs, not on PyPI) joins the build only where no installed prefix has the
# package (scripts/interface_paths.sh): with the PyPI wheels it is built into install/ (the
# hook points the wheels' exported Python include directories at this machine's headers), a
# stock Jazzy install uses its own. The CMake arguments only reach CMake packages.
build: $(BUILD_STAMP)
$(BUILD_STAMP): $(STAMP) $(SOURCES)
	$(ENV) colcon --log-base log/colcon build --symlink-install \
	    --base-paths src $$(scripts/interface_paths.sh) \
	    --event-handlers console_cohesion- summary- \
	    --cmake-args -DBUILD_TESTING=OFF \
	    -DCMAKE_PROJECT_INCLUDE=$(CURDIR)/interfaces/cmake/wheel_python_includes.cmake
	touch $@

mission: build
	$(ENV) python -m debris_bringup.launcher --world $(WORLD) --params $(PARAMS) \
	    $(if $(VIEW),--view) $(MISSION_ARGS)

# The three levels of test/ (unit: the cores, node: one node in-process, system: processes).
test: build
	$(ENV) python -m pytest -q test

test-unit: build
	$(ENV) python -m pytest -q test/unit

test-node: build
	$(ENV) python -m pytest -q test/node

test-system: build
	$(ENV) python -m pytest -q test/system

bench: bench-nmpc bench-recorder bench-paper bench-campaign bench-scale bench-orbit bench-graph bench-stall

bench-nmpc: build
	$(ENV) python bench/nmpc_bench.py

bench-recorder: build
	$(ENV) python bench/recorder_bench.py

bench-paper: build
	$(ENV) python bench/paper_bench.py

# headless missions on generated worlds of growing size (2D and 3D), new vs old planner
bench-scale: build
	$(ENV) python bench/scale_bench.py

# lockstep throughput of the default mission: separate processes vs composed (one process)
bench-graph: build
	$(ENV) python bench/graph_bench.py

# The LEO scenario on the Basilisk plant (CW and DI NMPC) and on the CW plant, side by side
bench-orbit: build
	$(ENV) python bench/orbit_bench.py

# WORLDS, SEED and EXECUTOR (process | dask) are arguments: make bench-campaign WORLDS=500 SEED=1
# TARGETS and OBSTACLES set the world class: the harder one is TARGETS=6 OBSTACLES=15
WORLDS ?= 500
SEED ?= 1
EXECUTOR ?= process
TARGETS ?= 4
OBSTACLES ?= 6
# CAMPAIGN names the result files: bench/results/$(CAMPAIGN).json, $(CAMPAIGN)_worlds.json
CAMPAIGN ?= campaign
bench-campaign: build
	$(ENV) python bench/campaign_bench.py --worlds $(WORLDS) --seed $(SEED) --executor $(EXECUTOR) \
		--targets $(TARGETS) --obstacles $(OBSTACLES) --out bench/results/$(CAMPAIGN).json \
		--details bench/results/$(CAMPAIGN)_worlds.json

# Best-effort samples lost while the recorder is stopped STALL s: Fast DDS defaults vs its profile.
TRIALS ?= 8
STALL ?= 2.5
bench-stall: build
	$(ENV) python bench/recorder_stall_bench.py --trials $(TRIALS) --stall $(STALL) --busy $(BUSY)

# The process-level tests ROUNDS times beside BUSY busy CPU loops: pass counts per test.
ROUNDS ?= 5
BUSY ?= 2
stress: build
	$(ENV) python bench/stress.py --rounds $(ROUNDS) --busy $(BUSY)

clean:
	rm -rf build install log
