# The two set-up commands of the README. Each creates .venv and installs from scratch.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/forward-dynamics

.PHONY: demo test lint install clean

$(BIN)/robomodel: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[dev]"
	touch $@

install: $(BIN)/robomodel

demo: install  ## the main job: the PC-ESN++ study on the bundled Baxter and KUKA data
	$(BIN)/robomodel bench forward-dynamics --dataset all --jobs 2 --out $(OUT)

test: install  ## lint, then the test suite
	$(BIN)/ruff check robomodel tests benchmarks
	$(BIN)/ruff format --check robomodel tests benchmarks
	$(BIN)/python -m pytest -n 2 -q

clean:
	rm -rf $(VENV) results
