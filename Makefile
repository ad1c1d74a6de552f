# seal_rig: `make run` and `make test` set everything up on first use (idempotent).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.seal_rig-installed
RUN_DIR ?= runs/set2_heavy_contact
RUN_TAU ?= 3000

.PHONY: setup run test bench validate clean

setup: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml requirements-ros.txt requirements-dev.txt
	@$(PYTHON) -c "import venv, ensurepip" 2>/dev/null || { \
	  echo "python3-venv missing: installing it with apt-get"; \
	  apt-get update && apt-get install -y python3-venv python3-pip; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements-ros.txt -r requirements-dev.txt
	$(PY) -m pip install --quiet -e .
	touch $(STAMP)

run: setup
	$(VENV)/bin/seal-rig simulate config/set2_heavy_contact.yaml --tau-end $(RUN_TAU) --out $(RUN_DIR)
	@echo "plots are in $(RUN_DIR)/ (h_min.png spectrum.png orbit.png contact_force.png), summary in $(RUN_DIR)/summary.json"

test: setup
	$(PY) -m pytest -ra tests

bench: setup
	$(PY) bench/bench_core.py

validate: setup
	$(PY) bench/validate.py

clean:
	rm -rf $(VENV) runs build install log *.egg-info
