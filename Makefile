# seal_rig: `make run` and `make test` set everything up on first use (idempotent).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.seal_rig-installed
RUN_DIR ?= runs/showcase
SCENARIO_DIR ?= runs/scenarios
# scenarios played side by side by `make scenarios` (empty: the number of cores)
JOBS ?=
# pytest-xdist workers for the ROS-free tests (auto: one a core)
TEST_WORKERS ?= auto
# pytest-xdist workers for the ROS tests without pacing or latency bounds (each on its own domain)
ROS_WORKERS ?= 2

.PHONY: setup browser run scenarios simulate test test-unit test-ros2 lint format bench clean

setup: $(STAMP)

$(STAMP): setup.py setup.cfg pyproject.toml package.xml requirements-ros.txt requirements-dev.txt
	@$(PYTHON) -c "import venv, ensurepip" 2>/dev/null || { \
	  echo "python3-venv missing: installing it with apt-get"; \
	  apt-get update && apt-get install -y python3-venv python3-pip; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements-ros.txt -r requirements-dev.txt
	$(PY) -m pip install --quiet -e .
	touch $(STAMP)

# the showcase: a speed excursion takes a seal from OK through WARN and ERROR back to OK (26 s)
run: setup
	rm -rf $(RUN_DIR)
	$(VENV)/bin/seal-rig scenario run speed_excursion --out $(RUN_DIR)
	@echo "report: $(RUN_DIR)/speed_excursion/report.html (alarms.png: the alarm timeline against the truth)"
	@echo "verdict: $(RUN_DIR)/speed_excursion/result.json, bag: $(RUN_DIR)/speed_excursion/bag"

# the whole scenario catalogue, with JUnit XML, JOBS side by side (docs/alarm_testing.md)
scenarios: setup
	rm -rf $(SCENARIO_DIR)
	$(VENV)/bin/seal-rig scenario run --all $(if $(JOBS),--jobs $(JOBS)) \
	  --junit $(SCENARIO_DIR)/results.xml --out $(SCENARIO_DIR)

simulate: setup
	$(VENV)/bin/seal-rig simulate config/set2_heavy_contact.yaml --tau-end 3000 --out runs/offline_set2_heavy_contact
	@echo "plots are in runs/offline_set2_heavy_contact/ (h_min.png spectrum.png orbit.png contact_force.png)"

# the browser tests' tools (Debian packages): Chromium, a virtual display, screenshots
browser:
	@command -v chromium >/dev/null && command -v Xvfb >/dev/null && command -v import >/dev/null || { \
	  echo "installing chromium, xvfb and imagemagick with apt-get (browser tests)"; \
	  apt-get update && apt-get install -y --no-install-recommends \
	    chromium xvfb imagemagick fonts-dejavu-core; }

# everything, in three parts: the ROS-free tests (unit, validation) on parallel workers; the tests
# that start nodes on ROS_WORKERS workers (each test claims a ROS domain of its own, machine-wide);
# then, one at a time, those that assert pacing, latency or wall-time bounds (marker `timing`):
# they want the cores they measure on. Each part runs even when an earlier one failed; the last
# line gives each part's exit code and wall time, and the target fails unless all three passed
test: setup browser
	t0=$$(date +%s); \
	$(PY) -m pytest -ra -n $(TEST_WORKERS) --dist loadfile -m "not ros" tests; free=$$?; t1=$$(date +%s); \
	$(PY) -m pytest -ra -n $(ROS_WORKERS) --dist loadfile --no-loadscope-reorder -m "ros and not timing" tests; ros=$$?; t2=$$(date +%s); \
	$(PY) -m pytest -ra -m "ros and timing" tests; timing=$$?; t3=$$(date +%s); \
	echo "make test: ROS-free exit $$free in $$((t1 - t0)) s, ROS in parallel exit $$ros in $$((t2 - t1)) s, ROS timing exit $$timing in $$((t3 - t2)) s"; \
	[ $$free -eq 0 ] && [ $$ros -eq 0 ] && [ $$timing -eq 0 ]

# everything ROS-free and quick (markers in pyproject.toml): the habit between commits. A test
# file stays on one worker (--dist loadfile): its module fixtures are computed once
test-unit: setup
	$(PY) -m pytest -ra -n $(TEST_WORKERS) --dist loadfile -m "not ros and not slow" tests

# the rig under the real ROS 2 command line (ros2 run / launch / topic / param / service,
# launch_test; a colcon build of the tree) and the nodes under every stop signal (docs/ros2.md).
# Needs ros2 and launch_test next to the interpreter or on PATH (.ci/run installs them), else
# these skip, saying so
test-ros2: setup
	$(PY) -m pytest -ra tests/test_ros2_cli.py tests/test_shutdown_signals.py

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

format: setup
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

bench: setup
	$(PY) bench/bench_core.py
	$(PY) bench/bench_simulator_node.py

clean:
	rm -rf $(VENV) runs build install log *.egg-info
