# camplan — two commands on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/camplan optimize environments/room10.yaml --out results/room10

# two pytest-xdist workers, one test file each at a time (module fixtures are built once):
# tests/conftest.py marks each file an xdist group (files that share per-process caches, one
# group) and collects the longest files first, which --no-loadscope-reorder keeps;
# bytecode caching on even where the environment turns it off (PYTHONDONTWRITEBYTECODE): the
# suite starts many Python processes (CLI runs, notebook kernels, Dask workers), and each
# would otherwise recompile camplan and the rewritten tests from source
test: $(STAMP)
	$(BIN)/ruff check camplan tests benchmarks notebooks
	env -u PYTHONDONTWRITEBYTECODE $(BIN)/python -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder --durations=10

lint: $(STAMP)
	$(BIN)/ruff check camplan tests benchmarks notebooks

bench: $(STAMP)
	$(BIN)/python benchmarks/visibility.py

clean:
	rm -rf $(VENV) build *.egg-info
