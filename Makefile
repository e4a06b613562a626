# Each target sets itself up on a fresh machine: `make demo`, `make test`, `make lint`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test quick lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# The package installs editable (PEP 660) with uv, put into the venv by its own pip: uv fetches
# in parallel and byte-compiles what it installs on every core (pip does it on one: about half
# of a pip install's 45 s). The bytecode must be there: where PYTHONDONTWRITEBYTECODE is set (as
# on these machines) an installed package is otherwise compiled again by every interpreter that
# imports it (pydrake, SciPy, pandas: 5-7 s a process instead of 2.2 s, measured). Where uv
# cannot be had, the venv's pip does the same install.
$(STAMP): $(BIN)/python pyproject.toml
	( $(BIN)/pip install --quiet uv && $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python -e '.[test,lint]' ) \
		|| $(BIN)/pip install --quiet -e '.[test,lint]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/drake-cable-arm reproduce --out results

# The suite on two xdist workers (tests sharing a session fixture share a worker: --dist
# loadgroup), then the real-time bridge tests alone, as they measure deadlines on a quiet machine.
# The work goes out in tests/conftest.py's order, the longest first (--no-loadscope-reorder:
# not xdist's own, by the number of tests in a group), so that both workers end together.
PYTEST := $(BIN)/python -m pytest -q -p no:cacheprovider
XDIST := -n 2 --dist loadgroup --no-loadscope-reorder

# The test runs cache the bytecode of the package and of the tests (in the __pycache__ folders
# git ignores), even where PYTHONDONTWRITEBYTECODE is set: collecting the suite takes 3.3 s a
# worker with it, 6.8 s without (measured), and every command a test starts gains too.
test quick: export PYTHONDONTWRITEBYTECODE =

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
