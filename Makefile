# Copyright 2026 The pickplace_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

# Entry points of the project. Each target is idempotent; see README.md.
SHELL := /bin/bash
VENV := $(CURDIR)/.venv
ROS_ENV := $(CURDIR)/scripts/ros-env
PYTEST_ARGS ?=

# The root folder is itself a package and colcon stops descending there, so the interface
# package beside it is named explicitly.
COLCON_BUILD := colcon --log-base log build --base-paths . pickplace_interfaces \
    --symlink-install \
    --cmake-args -DPython3_EXECUTABLE=$(VENV)/bin/python -DBUILD_TESTING=OFF

# The workspace is rebuilt only when something colcon installs has changed; with
# --symlink-install, edits to existing or new modules under pickplace_ros/ need no rebuild.
BUILD_INPUTS := package.xml setup.py setup.cfg $(wildcard resource/*) $(wildcard config/*.yaml) \
    $(wildcard launch/*.launch.py) \
    pickplace_interfaces/package.xml pickplace_interfaces/CMakeLists.txt \
    $(wildcard pickplace_interfaces/srv/*.srv) $(wildcard pickplace_interfaces/msg/*.msg) \
    $(wildcard pickplace_interfaces/action/*.action)
BUILD_STAMP := install/.pickplace-build-stamp

.PHONY: env build cli test lint demo bench soak clean distclean

SETUP_STAMP := .venv/.pickplace-setup-stamp

env: $(SETUP_STAMP)

# setup_env.sh checks a hash of these itself; the touch keeps make from asking again.
$(SETUP_STAMP): requirements/ros.txt requirements/dev.txt scripts/setup_env.sh
	@scripts/setup_env.sh
	@touch $@

build: $(BUILD_STAMP)

$(BUILD_STAMP): $(BUILD_INPUTS) $(SETUP_STAMP)
	@$(ROS_ENV) $(COLCON_BUILD)
	@touch $@

# The real ros2 CLI (ros2cli, launch, launch_ros) has no wheel: install it from the upstream
# source archives the machine provides beside the repository, once per archive or venv change
# (the stamp lives in the CLI workspace the installer builds, so removing either reinstalls).
# Without them nothing happens and the CLI tests are skipped. UPSTREAM=<dir> overrides.
UPSTREAM ?= $(firstword $(patsubst %/install-ros2-cli,%,$(wildcard \
    $(CURDIR)/../shared/upstream/install-ros2-cli /work/shared/upstream/install-ros2-cli)))
CLI_WS := $(CURDIR)/.ros2-cli-ws
CLI_STAMP := $(CLI_WS)/.pickplace-cli-stamp

ifeq ($(UPSTREAM),)
cli: env
	@echo "cli: no ../shared/upstream/install-ros2-cli (nor /work/shared/upstream): ros2 CLI" \
	    "not installed, the CLI tests will be skipped"
else
cli: $(CLI_STAMP)

$(CLI_STAMP): $(UPSTREAM)/install-ros2-cli $(wildcard $(UPSTREAM)/*.tar.gz) $(SETUP_STAMP)
	@echo "cli: installing the ros2 CLI from $(UPSTREAM) into $(VENV)"
	@$(UPSTREAM)/install-ros2-cli $(VENV) $(CLI_WS)
	@touch $@
endif

test: build
	@$(ROS_ENV) python -m pytest test/ -q -rfEs --durations=15 $(PYTEST_ARGS)

lint: env
	@$(ROS_ENV) python -m pytest -q test/test_flake8.py test/test_pep257.py test/test_copyright.py

demo: build
	@$(ROS_ENV) python -m pickplace_ros.demo

# Benchmark-only peers (Ruckig, TOPP-RA) go into the same venv, once per requirements change.
BENCH_STAMP := .venv/.pickplace-bench-stamp

$(BENCH_STAMP): requirements/bench.txt $(SETUP_STAMP)
	@echo "bench: installing requirements/bench.txt"
	@$(VENV)/bin/python -m pip install --disable-pip-version-check -q -r requirements/bench.txt \
	    2> >(grep -v "^WARNING: Location 'file://" >&2)
	@touch $@

bench: build $(BENCH_STAMP)
	@$(ROS_ENV) python bench/run.py

# A seeded random campaign over every mode, verified from samples; resumable (SOAK_STATE).
# SOAK_PROCESSES: worker processes (empty: every core). A short run: SOAK_SEEDS=0:40.
SOAK_SEEDS ?= 0:10000
SOAK_STATE ?= soak_state.jsonl
SOAK_PROCESSES ?=
soak: build
	@$(ROS_ENV) nice -n 19 python bench/soak.py --seeds $(SOAK_SEEDS) --state $(SOAK_STATE) \
	    $(if $(SOAK_PROCESSES),--processes $(SOAK_PROCESSES))

clean:
	rm -rf build install log .pytest_cache

distclean: clean
	rm -rf .venv
