# Thin wrapper over the project's own entry point (bioflight, see analysis/cli.py).
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.setup-done

.PHONY: setup report test test-one-thread lint clean board-outputs
setup: $(STAMP)
$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh

report: $(STAMP)
	$(PY) -m bioflight.analysis.cli report --out build/report

# Two pytest-xdist workers, one per core; the BLAS keeps its own thread count (see test-one-thread).
test: $(STAMP)
	$(PY) -m pytest -q -n 2

# The suite again with one BLAS thread (two pytest workers): nothing may depend on the thread count.
test-one-thread: $(STAMP)
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(PY) -m pytest -q -n 2 -p no:cacheprovider

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf build

board-outputs: $(STAMP)
	bash scripts/board_outputs.sh
