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

# Two pytest-xdist workers (one per core of the CI machine), a test file to a worker so its module
# fixtures are made once; then, alone, the tests marked serial (wall-clock tolerances of tens of
# ms: the attack suite, EGM timing, latency estimates). JOBS=0 runs the first part in this process.
JOBS ?= 2
test: $(STAMP)
	PYTHON=$(PYTHON) bash scripts/run_tests.sh $(JOBS)

# Everything but the tests marked slow (pyproject.toml's markers): the edit-test loop.
test-fast: $(STAMP)
	$(PYTHON) -m pytest -n $(JOBS) --dist loadfile -m "not slow and not serial"
	$(PYTHON) -m pytest -m "serial and not slow"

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
