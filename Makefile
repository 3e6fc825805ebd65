# MuscleBench: two commands do everything.
#   make run    set up .venv and open the workbench (the phantom study when there is none)
#   make test   set up .venv, lint (imports, ruff, mypy on pipeline) and run the whole suite (GUI tests under Xvfb when there is no display)
#   make test-fast  the unit tests alone (no GUI, nothing slow), in under 30 seconds
#   make bench  run the benchmarks, print their figures and write them to docs/benchmarks.md

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

# Run under Xvfb when there is no display.
ifeq ($(strip $(DISPLAY)),)
XRUN := xvfb-run -a -s "-screen 0 1600x1000x24"
else
XRUN :=
endif

.PHONY: run test test-fast bench screenshots lint sysdeps clean

sysdeps:
	@bash scripts/sysdeps.sh

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	$(BIN)/python scripts/compile_kernels.py
	@touch $(STAMP)

run: sysdeps $(STAMP)
	$(XRUN) $(BIN)/musclebench gui $(STUDY)

lint: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test: sysdeps $(STAMP) lint
	QT_API=pyside6 $(XRUN) $(BIN)/python -m pytest -q -p no:cacheprovider $(PYTEST_ARGS)

test-fast: $(STAMP)
	QT_API=pyside6 QT_QPA_PLATFORM=offscreen $(BIN)/python -m pytest -q -p no:cacheprovider -m "not gui and not slow" $(PYTEST_ARGS)

bench: sysdeps $(STAMP)
	QT_API=pyside6 $(XRUN) $(BIN)/musclebench bench all --markdown docs/benchmarks.md

screenshots: sysdeps $(STAMP)
	for script in scripts/screenshot_*.py; do QT_API=pyside6 $(XRUN) $(BIN)/python $$script || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
