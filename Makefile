# Each target sets itself up on a fresh machine: `make demo`, `make test`, `make lint`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,lint]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/drake-cable-arm reproduce --out results

test: $(STAMP)
	$(BIN)/python -m pytest -q tests

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: $(STAMP)
	$(BIN)/python benchmarks/speed.py --out benchmarks/results.json
	$(BIN)/python benchmarks/accuracy.py --out benchmarks/results.json
	$(BIN)/python benchmarks/campaign.py --out benchmarks/results.json
	$(BIN)/python benchmarks/bridge.py --out benchmarks/bridge.json
	$(BIN)/python benchmarks/report.py benchmarks/results.json

clean:
	rm -rf $(VENV) results
