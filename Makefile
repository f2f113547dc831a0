PYTHON ?= python3
STAMP := .make/installed

.PHONY: setup demo test bench lint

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

bench: $(STAMP)
	$(PYTHON) bench/solver.py

lint: $(STAMP)
	$(PYTHON) -m ruff check libcal schemas services tests bench
	$(PYTHON) -m mypy libcal schemas services
