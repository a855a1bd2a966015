# Bootstrap a local virtual environment and run damcrack from it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test validate bench clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $(STAMP)

## main job: damcrack assess on the built-in default scenario, report into results/default
run: $(STAMP)
	$(BIN)/damcrack assess --out results/default

## fast test suite (CI runs this), on two worker processes (pytest-xdist; CI has two cores)
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup -m "not slow"

validate: $(STAMP)
	$(BIN)/damcrack validate --json results/validation.json --markdown results/validation.md

bench: $(STAMP)
	$(BIN)/python benchmarks/seepage.py
	$(BIN)/python benchmarks/erosion.py
	$(BIN)/python benchmarks/filters.py
	$(BIN)/python benchmarks/fines.py
	$(BIN)/python benchmarks/risk.py
	$(BIN)/python benchmarks/grains_fluid.py

clean:
	rm -rf $(VENV) results
