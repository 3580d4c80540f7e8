# SpiRob Predict: every target builds its own .venv (Python 3.11) from the pinned requirements.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
PKGS := spirob_description spirob_msgs_py spirob_sim spirob_hardware spirob_predictor
STAMP := $(VENV)/.installed
# Every ROS process stays on this machine and in its own DDS domain.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 37
export MUJOCO_GL ?= egl
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: all demo test test-fast venv reproduce bench colcon clean

all: test

$(STAMP): requirements.txt constraints.txt $(foreach p,$(PKGS),src/$(p)/setup.py)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade "pip>=24"
	$(PY) -m pip install -q -r requirements.txt -c constraints.txt
	$(PY) -m pip install -q --no-deps --no-build-isolation --config-settings editable_mode=compat $(foreach p,$(PKGS),-e src/$(p))
	touch $(STAMP)

venv: $(STAMP)

# The online demo: sim_node, command_player, predictor_node (shipped checkpoint) and
# recorder_node for 30 s of robot time, then one PNG per prediction instant; first the
# simulated body shapes of both scenarios (repeats overlaid).
demo: $(STAMP)
	$(PY) -m spirob_sim.demo_shapes --out demo_out/shapes --repeats 6
	$(PY) -m spirob_predictor.apps.demo --out demo_out/online --replace

test: $(STAMP)
	$(PY) -m pytest -n 2 test

# The maintainer's quick loop: everything but the `slow` and `ros` tests (markers in pytest.ini).
test-fast: $(STAMP)
	$(PY) -m pytest -n 2 -q -m "not slow and not ros" test

# The paper's comparison (issue 4): datasets, every model on both scenarios, evaluation, tables.
# Resumable: finished models are skipped, so the work can be spread over several sessions.
reproduce: $(STAMP)
	$(PY) -m spirob_predictor.apps.reproduce

bench: $(STAMP)
	for f in bench/bench_*.py; do $(PY) $$f || exit 1; done

# colcon-bash (pinned) writes install/setup.bash, which the README's lab-machine section sources.
colcon: $(STAMP)
	$(VENV)/bin/colcon build --base-paths src --build-base build --install-base install
	test -f install/setup.bash

clean:
	rm -rf build install log demo_out
