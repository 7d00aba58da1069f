# Quick start: `make demo` (the paper scenario through the node graph) and `make test`.
# Both create .venv from requirements.txt when it is missing or older than the pins.
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SCENARIO ?= config/scenarios/paper.yaml

.PHONY: demo simulate test lint typecheck clean

$(STAMP): requirements.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $@

demo: $(STAMP)
	$(PY) -m dp_hil simulate $(SCENARIO)

simulate: $(STAMP)
	$(PY) -m dp_hil simulate $(SCENARIO) --json

lint: $(STAMP)
	$(VENV)/bin/ruff check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy

test: lint typecheck
	$(PY) -m pytest

clean:
	rm -rf $(VENV) build install log .pytest_cache .mypy_cache .ruff_cache
