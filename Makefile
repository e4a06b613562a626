# Each target sets itself up on a fresh machine: `make demo`, `make test`, `make lint`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test quick lint bench clean

# The venv is made without pip (ensurepip takes 4-5 s); the system's pip puts uv into it (pip
# --python), and uv installs the package editable (PEP 660) with its dependencies, and pip, in
# about 2 s. Where that cannot be done (no pip >= 22.3 beside $(PYTHON), no uv), the venv gets
# its own pip, which does the same install.
$(BIN)/python:
	$(PYTHON) -m venv --without-pip $(VENV)

# Then the installed packages are byte-compiled on every core, but for their test suites, the
# installers, what no command imports (pygments, MOSEK's Python API, which the drake wheel
# brings) and fontTools (only an svg or pdf figure loads a few of its modules): where
# PYTHONDONTWRITEBYTECODE is set (as on these machines) an installed package is otherwise
# compiled again by every interpreter that imports it (pydrake, SciPy, pandas: 5-7 s a process
# instead of 2.2 s, measured). Measured on the 2-core machine: the install 5 s, the
# compilation 6.2 s (13.5 s for everything, as uv --compile-bytecode does).
NOCOMPILE := /(tests?|_vendor|pip|setuptools|pkg_resources|fontTools|pygments|mosek)/
$(STAMP): $(BIN)/python pyproject.toml
	( $(PYTHON) -m pip --python $(BIN)/python install --quiet uv \
		&& $(BIN)/uv pip install --quiet --python $(BIN)/python -e '.[test,lint]' pip ) \
		|| ( $(BIN)/python -m ensurepip --default-pip && $(BIN)/python -m pip install --quiet -e '.[test,lint]' )
	$(BIN)/python -m compileall -q -j 0 -x '$(NOCOMPILE)' \
		"$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" > /dev/null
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
	$(BIN)/python benchmarks/loading.py --out benchmarks/results.json
	$(BIN)/python benchmarks/bridge.py --out benchmarks/bridge.json
	$(BIN)/python benchmarks/report.py benchmarks/results.json

clean:
	rm -rf $(VENV) results
