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
PYTEST_ARGS ?=

.PHONY: help setup check build test demo lint clean distclean FORCE

help:
	@echo "make setup   create .venv/, install the pinned requirements, colcon-build ros2_ws/ (idempotent)"
	@echo "make test    setup, then every test (tests/ and src/*/test/) with the workspace sourced"
	@echo "make demo    setup, then the stairs demo if it exists (otherwise says what exists)"
	@echo "make build   colcon-build ros2_ws/ again"
	@echo "make lint    ruff"
	@echo "make clean   remove ros2_ws/{build,install,log} and the stamps (distclean: also .venv/ and out/)"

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

test: setup
	@source scripts/env.sh && BIPED_REQUIRE_INSTALL=1 python -m pytest $(PYTEST_ARGS) tests $$(ls -d src/*/test 2>/dev/null)

demo: setup
	@scripts/demo.sh

lint: $(STAMPS)/venv
	@$(VENV)/bin/ruff check .

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log $(STAMPS) .pytest_cache .ruff_cache

distclean: clean
	rm -rf $(VENV) out

FORCE:
