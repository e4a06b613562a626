# Each target sets itself up on a fresh machine: `make demo`, `make test`, `make lint`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test quick lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# The venv's own pip (23.2 with Python 3.11) installs the package editable (PEP 660): no
# upgrade of pip first (it cost 2.4 s CPU, measured).
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet -e '.[test,lint]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/drake-cable-arm reproduce --out results

# The suite on two xdist workers (tests sharing a session fixture share a worker: --dist
# loadgroup), then the real-time bridge tests alone, as they measure deadlines on a quiet machine.
# The work goes out in tests/conftest.py's order, the longest first (--no-loadscope-reorder:
# not xdist's own, by the number of tests in a group), so that both workers end together.
PYTEST := $(BIN)/python -m pytest -q -p no:cacheprovider
XDIST := -n 2 --dist loadgroup --no-loadscope-reorder

test: $(STAMP)
	$(PYTEST) $(XDIST) -m "not serial" --durations=20 tests
	$(PYTEST) -m serial tests

# The edit loop: no subprocess studies, no bridge processes, no Chromium (tests marked slow).
quick: $(STAMP)
	$(PYTEST) $(XDIST) -m "not slow and not serial" tests

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	$(BIN)/python benchmarks/speed.py --out benchmarks/results.json
	$(BIN)/python benchmarks/accuracy.py --out benchmarks/results.json
	$(BIN)/python benchmarks/campaign.py --out benchmarks/results.json
	$(BIN)/python benchmarks/startup.py --out benchmarks/results.json
	$(BIN)/python benchmarks/figures.py --out benchmarks/results.json
	$(BIN)/python benchmarks/bridge.py --out benchmarks/bridge.json
	$(BIN)/python benchmarks/report.py benchmarks/results.json

clean:
	rm -rf $(VENV) results
