# ricsmc: two commands on a fresh machine: `make demo` (the paper study on the twin) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test readme lint bench mutate clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/ricsmc paper --out out/paper

test: $(STAMP)
	$(BIN)/python -m pytest

readme: $(STAMP)  # every command line of the README, in order, shortened (tests/test_readme.py; 15-25 min)
	RICSMC_README_TEST=1 $(BIN)/python -m pytest -q -s tests/test_readme.py

# mutation score with Cosmic Ray (tools/mutation_score.py; hours for `all`): make mutate MODULE=metrics BUDGET=1800
mutate: $(STAMP)
	$(BIN)/python tools/mutation_score.py $(or $(MODULE),all) --budget $(or $(BUDGET),1800)

lint: $(STAMP)
	$(BIN)/ruff check src tests tools benchmarks
	$(BIN)/ruff format --check src tests tools benchmarks
	$(BIN)/mypy src
	$(BIN)/lint-imports  # the layering of docs/architecture.md ([tool.importlinter] in pyproject.toml)

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_throughput.py

clean:
	rm -rf $(VENV) out .pytest_cache
