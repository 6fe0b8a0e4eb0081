# hga_pointing: the two commands are 'make campaign' and 'make test'.
# Every target sets everything up first through 'setup', which is
# idempotent: stamp files under .stamps/ make a second run take seconds,
# and a change to a .msg file rebuilds hga_msgs.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := help

STAMPS := .stamps
WITH_ENV := scripts/with-env
COLCON := mkdir -p $(STAMPS) && flock $(STAMPS)/colcon.lock $(WITH_ENV) colcon build --paths . hga_msgs --event-handlers console_cohesion+

MSG_SOURCES := $(shell find hga_msgs -type f -not -name '*~')
PY_SOURCES := $(shell find hga_pointing -name '*.py') setup.py setup.cfg package.xml \
              resource/hga_pointing $(wildcard config/*.yaml config/*.xml config/foxglove/*.json launch/*.launch.py)

PYTEST_ARGS ?=

.PHONY: help setup build lint test campaign plan bench clean distclean

help:
	@echo "make campaign   set up everything, run the full MVM'73 calibration campaign through the node graph"
	@echo "make test       set up everything, run the lint and type checks and the whole test suite"
	@echo "make lint       set up everything, run ruff (ruff.toml) and mypy (setup.cfg [mypy])"
	@echo "make plan       set up everything, predict Table A1 and optimise the schedule (hga-plan; writes out/plan_schedule.yaml)"
	@echo "make bench      set up everything, run the benchmarks (BENCH_ARGS=--quick: a few minutes); writes bench/results.json"
	@echo "make setup      create .venv, install pinned ROS 2 Kilted wheels and dependencies, colcon-build"
	@echo "make clean      remove build/, install/, log/ and the build stamps (keeps .venv)"
	@echo "make distclean  clean, and remove .venv"

setup: $(STAMPS)/hga_pointing.built

$(STAMPS)/venv.ok: requirements.txt requirements-runtime.txt requirements-lock.txt scripts/bootstrap.sh scripts/fix_cmake_paths.py
	@mkdir -p $(STAMPS)
	scripts/bootstrap.sh
	@touch $@

$(STAMPS)/hga_msgs.built: $(STAMPS)/venv.ok $(MSG_SOURCES)
	$(COLCON) --packages-select hga_msgs --cmake-args -DBUILD_TESTING=OFF
	@touch $@

# Byte-compiled once here: with PYTHONDONTWRITEBYTECODE set (this machine sets it) neither
# setuptools' install nor an import writes bytecode, and every node, tool and test process
# would compile the package's modules again at its start (0.1-0.15 s each, measured).
$(STAMPS)/hga_pointing.built: $(STAMPS)/hga_msgs.built $(PY_SOURCES)
	$(COLCON) --packages-select hga_pointing
	$(WITH_ENV) python -m compileall -q -j 0 hga_pointing install/hga_pointing/lib
	@touch $@

build: setup

# A ruff or mypy finding fails 'make test' before any test runs.
lint: setup
	$(WITH_ENV) ruff check .
	$(WITH_ENV) mypy

test: setup lint
	$(WITH_ENV) python -m pytest test $(PYTEST_ARGS)

CAMPAIGN_NAME ?= campaign_seed0
# Lockstep time, as fast as the graph runs: the offline campaign's answer, bit for bit
# (README, "Graph versus offline").
# SCHEDULE=FILE flies another schedule (hga-plan writes one: config/schedule_planned.yaml).
SCHEDULE ?=
CAMPAIGN_ARGS ?= --seed 0 --name $(CAMPAIGN_NAME) $(if $(SCHEDULE),--schedule $(SCHEDULE))
PLAN_ARGS ?=
BENCH_ARGS ?=

campaign: setup
	$(WITH_ENV) hga-campaign $(CAMPAIGN_ARGS)
	$(WITH_ENV) hga-report bags/$(CAMPAIGN_NAME)

plan: setup
	$(WITH_ENV) hga-plan $(PLAN_ARGS)

bench: setup
	$(WITH_ENV) python scripts/bench.py $(BENCH_ARGS)

clean:
	rm -rf build install log $(STAMPS)

distclean: clean
	rm -rf .venv
