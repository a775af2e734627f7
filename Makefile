# ppcrl: the two set-up commands are `make run` and `make test` (see README.md).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench reproduce campaign clean bytecode

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e ".[campaign,test]"
	touch $(STAMP)

## ppcrl's own bytecode, as a wheel install writes it (the editable install does not, and
## PYTHONDONTWRITEBYTECODE would have every start compile the sources again); quick when fresh
bytecode: $(STAMP)
	$(BIN)/python -m compileall -q src

## install and run the default scenario, writing runs/paper/
run: bytecode
	$(BIN)/ppcrl run paper --out runs/paper

## install everything (every extra, test tools) and run the whole suite, no skips
test: bytecode
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q -p no:cacheprovider

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

bench: bytecode
	$(BIN)/ppcrl bench --json runs/bench.json

reproduce: $(STAMP)
	$(BIN)/ppcrl reproduce --out docs/report

campaign: $(STAMP)
	$(BIN)/ppcrl campaign robustness --out runs/robustness

clean:
	rm -rf $(VENV) runs .pytest_cache
