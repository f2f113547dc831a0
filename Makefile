PYTHON ?= python3
STAMP := .make/installed

.PHONY: setup demo test test-fast bench lint

$(STAMP): pyproject.toml
	bash scripts/setup.sh
	@mkdir -p .make && touch $(STAMP)

setup: $(STAMP)

# make demo ROBOT=emulated-rws1|emulated-rws2: the same cell against an emulated ABB controller
ROBOT ?= simulated
demo: $(STAMP)
	$(PYTHON) -m services.cli cell-demo --robot $(ROBOT)

test: $(STAMP)
	$(PYTHON) -m pytest

# Everything but the tests marked slow (pyproject.toml's markers): the edit-test loop.
test-fast: $(STAMP)
	$(PYTHON) -m pytest -m "not slow"

bench: $(STAMP)
	$(PYTHON) bench/solver.py

# What .ci/run checks before the tests: ruff's rules and formatting, mypy (strict on libcal), the
# package layers (python -m services.tools.layers exits 1 on a forbidden import).
lint: $(STAMP)
	$(PYTHON) -m ruff check libcal schemas services tests bench
	$(PYTHON) -m ruff format --check libcal schemas services tests bench
	$(PYTHON) -m mypy --strict libcal
	$(PYTHON) -m mypy schemas services
	$(PYTHON) -m services.tools.layers
