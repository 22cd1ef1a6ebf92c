# Two entry points: `make run` (the default study) and `make test` (lint + full test suite).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: run test lint bench clean

# PYTHONWARNINGS reaches pip's build backend: setuptools' notes on its experimental ext-modules
# table and on editable installs are not the user's business (`make run` stays quiet).
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	PYTHONWARNINGS=ignore $(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/satid run --out out/default

# The filter, stream and closed-loop tests run a second time on the readable Python forms.
FALLBACK_TESTS := tests/test_acs_mekf.py tests/test_gyro_stream.py tests/test_gyro_quantizer.py \
	tests/test_flight_loop.py tests/test_closed_loop.py

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n auto README.md tomlconfig spacecraft gyro identification acs runs tests
	SATID_PURE_PYTHON=1 $(BIN)/python -m pytest -q -n auto $(FALLBACK_TESTS) acs gyro

bench: $(STAMP)
	for b in benchmarks/*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
