# balloon-pipeline: `make help` lists the targets.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CONFIG ?= configs/default.toml
OUT    ?= out
# The rerun CLI writes analytics settings under $HOME: keep them inside the project, off.
RERUN_ENV := HOME=$(CURDIR)/.venv/home
# Python keeps the bytecode of what it imports (uv installs none): where the environment
# sets PYTHONDONTWRITEBYTECODE, every process would compile numba, xarray, pandas and the
# package from source at each import (numba alone 2 s, the wind-field kernels 4.6 s).
unexport PYTHONDONTWRITEBYTECODE

.DEFAULT_GOAL := help
.PHONY: help setup run test lint bench view view-web nightly clean

help: ## list the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  make %-10s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

# uv resolves and installs the wheels in parallel (pip took 55 s), then numba compiles the
# wind-field and P_good kernels once, into its cache beside the modules.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet uv
	$(BIN)/uv pip install --quiet --python $(BIN)/python -e '.[test]'
	$(BIN)/python -c "import pipeline.atmosphere.level_kernels, pipeline.stats.p_good_kernel"
	@mkdir -p $(VENV)/home
	@touch $(STAMP)

setup: $(STAMP) ## create .venv and install the package with its test extra

run: $(STAMP) ## every stage on the embedded default (writes the synthetic world first)
	$(BIN)/balloon-pipeline run --config $(CONFIG)

test: $(STAMP) ## the test suite (unit and end-to-end), across the cores (pytest-xdist)
	$(BIN)/python -m pytest -n auto --dist loadgroup

lint: $(STAMP) ## ruff (check, format), import-linter contracts (layers, stages import no stage), mypy
	$(BIN)/ruff check pipeline tests benchmarks
	$(BIN)/ruff format --check pipeline tests benchmarks
	$(BIN)/lint-imports
	$(BIN)/mypy

bench: $(STAMP) ## benchmarks with ratios against baselines measured in the same run
	$(BIN)/python -m benchmarks

view: $(STAMP) ## open the recordings in the rerun viewer (analytics off)
	@mkdir -p $(VENV)/home
	$(RERUN_ENV) $(BIN)/rerun analytics disable >/dev/null 2>&1 || true
	$(RERUN_ENV) $(BIN)/rerun $(OUT)/recordings/*.rrd

view-web: $(STAMP) ## serve the recordings to a browser (PORT=9090 GRPC_PORT=9876 HOST=127.0.0.1), Ctrl-C stops
	$(BIN)/balloon-pipeline view --web --out $(OUT) $(if $(PORT),--port $(PORT),) \
		$(if $(GRPC_PORT),--grpc-port $(GRPC_PORT),) $(if $(HOST),--host $(HOST),)

nightly: $(STAMP) ## the nightly job for DAY=YYYY-MM-DD (default: latest covered day); FETCH=1 fetches first
	$(BIN)/balloon-pipeline nightly --config $(CONFIG) $(if $(DAY),--day $(DAY),) $(if $(FETCH),--fetch,)

clean: ## remove outputs, generated data and caches (keeps .venv)
	rm -rf $(OUT) data .pytest_cache .ruff_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
