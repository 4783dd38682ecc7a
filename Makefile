# Quick start: `make demo` (main job) and `make test`. Both create .venv if missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench table2 mutation clean

$(STAMP): setup.py package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[ros,test,batch,fast]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/taxi-demo --route reference

# pytest-xdist: TEST_JOBS processes (default 2), each test file whole in one of them (its module
# fixtures, such as the batch tests' Ray, start once) and on its own DDS domains (test/conftest.py).
# The SIGINT tests time each exit against 1 s, so they run afterwards, alone on the machine.
# One BLAS thread: on 2 cores threading slows the sparse solves.
SIGNALS := test/test_ros_signals.py
test: $(STAMP)
	$(BIN)/ruff check taxi_planner test benchmarks launch
	$(BIN)/lint-imports
	$(BIN)/mypy
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q -n $(or $(TEST_JOBS),2) --dist loadfile --no-loadscope-reorder --durations=25 --ignore=$(SIGNALS) test
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q $(SIGNALS)

lint: $(STAMP)
	$(BIN)/ruff check taxi_planner test benchmarks launch
	$(BIN)/lint-imports
	$(BIN)/mypy

# mutmut on the core against the fast value-checking tests ([tool.mutmut] in pyproject.toml);
# not part of `make test`. Survivors and their dispositions: docs/mutation.md.
mutation: $(STAMP)
	$(BIN)/mutmut run --max-children $(or $(MUTATION_JOBS),1)
	$(BIN)/mutmut results

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_plan.py

table2: $(STAMP)
	$(BIN)/python -m taxi_planner.apps.cli table2

clean:
	rm -rf $(VENV) build install log *.egg-info mutants
