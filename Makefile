# Entry points of the project. Every target sets up .venv first (a no-op when up to date).
SHELL := /bin/bash
# Discovery stays on this machine unless the caller says otherwise (scripts/env.sh also
# sets a private ROS_DOMAIN_ID and a log directory for every target below).
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
ENV := source scripts/env.sh &&

.PHONY: setup test lint mission benchmark-quick clean

setup:
	./scripts/setup.sh

# The whole test suite: lint, type check, unit tests and the process-level ROS tests.
test: setup
	$(ENV) python -m pytest -q test

lint: setup
	$(ENV) ruff check . && mypy

# The main job: the five nodes as processes, a sequence of goals, a report folder.
mission: setup
	$(ENV) oval_mission $(ARGS)

benchmark-quick: setup
	$(ENV) oval_benchmark --preset quick $(ARGS)

clean:
	rm -rf build .venv .ros_log .pytest_cache .mypy_cache
