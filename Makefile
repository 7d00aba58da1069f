# Quick start: `make demo` (the paper scenario through the node graph) and `make test`.
# Both create .venv from requirements.txt when it is missing or older than the pins.
# Every ROS process keeps DDS on this machine; pick a domain with DOMAIN_ID=<n>.
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SCENARIO ?= config/scenarios/paper.yaml
DOMAIN_ID ?= $(or $(ROS_DOMAIN_ID),0)
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST

.PHONY: demo simulate colcon test test-fast lint typecheck clean

$(STAMP): requirements.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $@

demo: $(STAMP)
	$(PY) -m dp_hil run $(SCENARIO) --mode lockstep --domain-id $(DOMAIN_ID)

simulate: $(STAMP)
	$(PY) -m dp_hil simulate $(SCENARIO)

lint: $(STAMP)
	$(VENV)/bin/ruff check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy

# The tiers (test/README.md): unit and loop tests are CPU only and share both cores (pytest-xdist);
# node and graph tests start DDS participants and real processes, one test at a time; each tier
# ends with its slowest tests (--durations), where a shorter suite starts.
test: lint typecheck
	$(PY) -m pytest -n 2 --dist worksteal --durations=15 test/unit test/loop
	$(PY) -m pytest --durations=25 test/node test/graph

# the edit loop: lint, types and the unit tests
test-fast: lint typecheck
	$(PY) -m pytest -q -n 2 --dist worksteal test/unit

colcon: $(STAMP)
	$(VENV)/bin/colcon build --base-paths . --build-base build --install-base install

clean:
	rm -rf $(VENV) build install log .pytest_cache .mypy_cache .ruff_cache .hypothesis
