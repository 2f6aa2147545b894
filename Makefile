# Thin wrapper over the project's own entry point (bioflight, see analysis/cli.py).
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.setup-done

.PHONY: setup report test clean board-outputs
setup: $(STAMP)
$(STAMP): pyproject.toml scripts/setup.sh
	bash scripts/setup.sh

report: $(STAMP)
	$(PY) -m bioflight.analysis.cli report --out build/report

test: $(STAMP)
	$(PY) -m pytest -q

clean:
	rm -rf build

board-outputs: $(STAMP)
	bash scripts/board_outputs.sh
