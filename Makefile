# One-command workspace. `make setup` is idempotent: stamps under .stamps/ record what is up to date, so a
# second run with nothing changed only re-checks the prerequisites.
SHELL := /bin/bash
.DEFAULT_GOAL := help

VENV := .venv
STAMPS := .stamps
# every source file of the ROS packages: a change to any of them rebuilds the workspace
SRC_FILES := $(shell find src -type f -not -path '*/__pycache__/*' -not -name '*.pyc' -not -path '*.egg-info/*' 2>/dev/null)
# a stamp is not trusted if what it stands for has been deleted
FORCE_VENV := $(if $(wildcard $(VENV)/bin/python),,FORCE)
FORCE_BUILD := $(if $(and $(wildcard ros2_ws/install/setup.bash),$(wildcard $(VENV)/bin/biped)),,FORCE)
# what pytest runs: every test unless given, e.g. make test PYTEST_ARGS="-x -q src/biped_core/test"
PYTEST_ARGS ?= tests $(wildcard src/*/test)
# the Python packages mypy checks (one per ROS package with Python code, see mypy.ini)
TYPECHECK_PACKAGES := biped_core biped_gait biped_sim biped_mpc biped_bringup biped_ros

.PHONY: help setup check build test pytest demo lint typecheck clean distclean FORCE

help:
	@echo "make setup   create .venv/, install the pinned requirements, colcon-build ros2_ws/ (idempotent)"
	@echo "make test    setup, then lint, typecheck and pytest, stopping at the first that fails (what CI runs)"
	@echo "make pytest  setup, then every test (tests/ and src/*/test/) with the workspace sourced;"
	@echo "             PYTEST_ARGS=\"-x -q src/biped_core/test\" runs those instead (for make test too)"
	@echo "make demo    setup, then the stairs demo if it exists (otherwise says what exists)"
	@echo "make build   colcon-build ros2_ws/ again"
	@echo "make lint    ruff (ruff.toml)"
	@echo "make typecheck  mypy on every package under src/ (mypy.ini: strict on the core, default on shells)"
	@echo "make clean   remove ros2_ws/{build,install,log}, the stamps and caches (distclean: also .venv/ and out/)"

setup: $(STAMPS)/build

check:
	@scripts/setup.sh check

$(STAMPS)/venv: requirements.txt requirements.lock.txt scripts/setup.sh scripts/repair_wheel_cmake.py $(FORCE_VENV) | check
	@scripts/setup.sh venv
	@mkdir -p $(STAMPS) && touch $@

$(STAMPS)/build: $(STAMPS)/venv scripts/env.sh $(SRC_FILES) $(FORCE_BUILD) | check
	@scripts/setup.sh build
	@touch $@

build: $(STAMPS)/venv
	@scripts/setup.sh build
	@touch $(STAMPS)/build

# lint, then the type check, then the tests; make stops at the first that fails
test: setup
	@$(MAKE) --no-print-directory lint
	@$(MAKE) --no-print-directory typecheck
	@$(MAKE) --no-print-directory pytest

pytest: setup
	@source scripts/env.sh && BIPED_REQUIRE_INSTALL=1 python -m pytest $(PYTEST_ARGS)

demo: setup
	@scripts/demo.sh

lint: $(STAMPS)/venv
	@$(VENV)/bin/ruff check .

# the source tree, not the install space: mypy.ini's mypy_path finds the packages under src/
typecheck: $(STAMPS)/venv
	@$(VENV)/bin/mypy --config-file mypy.ini $(TYPECHECK_PACKAGES:%=-p %)

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log $(STAMPS) .pytest_cache .ruff_cache .mypy_cache

distclean: clean
	rm -rf $(VENV) out

FORCE:
