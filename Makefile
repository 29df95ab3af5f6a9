# Set-up and the two main jobs. Each target creates the virtual environment it needs.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= results/quick

.PHONY: reproduce reproduce-full test lint bench install clean

$(BIN)/tlharl: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,ray]"
	touch $(BIN)/tlharl

install: $(BIN)/tlharl

## The main job at reduced scale (about a minute): results, figures and report in $(OUT)
reproduce: install
	$(BIN)/tlharl reproduce --quick --out $(OUT)

## The paper's three experiments at the paper's scale (30 sessions each): results/
reproduce-full: install
	$(BIN)/tlharl reproduce --out results

## Lint and the whole test suite
test: install
	$(BIN)/ruff check src tests
	$(BIN)/python -m pytest -q

lint: install
	$(BIN)/ruff check src tests

bench: install
	$(BIN)/tlharl bench

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .ruff_cache
