# ricsmc: two commands on a fresh machine: `make demo` (the paper study on the twin) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test readme lint bench clean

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

lint: $(STAMP)
	$(BIN)/ruff check src tests tools benchmarks
	$(BIN)/ruff format --check src tests tools benchmarks
	$(BIN)/mypy src

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_throughput.py

clean:
	rm -rf $(VENV) out .pytest_cache
