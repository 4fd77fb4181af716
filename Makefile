# The two set-up commands of the README. Each creates .venv and installs from scratch.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/forward-dynamics

.PHONY: demo study test docs lint install clean

$(BIN)/robomodel: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[dev]"
	touch $@

install: $(BIN)/robomodel

demo: install  ## the headline of the PC-ESN++ study on the bundled Baxter and KUKA data (minutes)
	$(BIN)/robomodel bench forward-dynamics --preset headline --dataset all --jobs 2 --out $(OUT)

study: install  ## the whole PC-ESN++ study, the committed tables of docs/ (about 40 min on 2 cores)
	$(BIN)/robomodel bench forward-dynamics --preset full --dataset all --jobs 2 --out $(OUT)

test: install  ## lint, then the test suite
	$(BIN)/ruff check robomodel tests benchmarks
	$(BIN)/ruff format --check robomodel tests benchmarks
	$(BIN)/python -m pytest -n 2 -q

# The guide and the API reference as a static site in site/, offline and strict: a
# warning (a broken link, a cross-reference that does not resolve) fails the build. Not
# --quiet: it drops the warnings before --strict counts them.
docs: install  ## the documentation site: the guide and the API reference, in site/
	$(BIN)/pip install -q -e ".[docs]"
	$(BIN)/ruff check docs/api
	$(BIN)/ruff format --check docs/api
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

clean:
	rm -rf $(VENV) results site
