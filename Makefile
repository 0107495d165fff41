# Two commands do everything on a fresh machine with nothing but Python:
#   make run   - the main job on the simulated rig
#   make test  - the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: run test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Stamps re-run the install (which compiles the C cores in place) when the project or a C source changes.
CSRC := setup.py $(wildcard rig/csrc/*.[ch] sim_backend/csrc/*.[ch] firmware_protocol/csrc/*.[ch])

$(VENV)/.installed-run: pyproject.toml $(CSRC) | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[plot,monitor,campaign]'
	touch $@

$(VENV)/.installed-test: pyproject.toml $(CSRC) | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test,plot,monitor,campaign]'
	touch $@ $(VENV)/.installed-run

# The main job: FS1 through the Section 7 experiment on the simulated rig, with Figures 9-12.
run: $(VENV)/.installed-run
	$(BIN)/rig run --plot

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

lint: $(VENV)/.installed-test
	$(BIN)/ruff check .

bench: $(VENV)/.installed-test
	for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) runs .pytest_cache
