#!/usr/bin/env bash
# `make test`: the suite in two runs, and one exit code for both.
#   1. every test but those marked serial, on $1 pytest-xdist workers (0: in this process), a test
#      file to a worker so its module fixtures are made once;
#   2. the tests marked serial, alone (they assert wall-clock tolerances of tens of ms, which a
#      second worker on the same cores would eat).
# pytest's exit code 5 (no tests collected) of either run is passed on as 5: the suite's wiring is
# broken (.ci/run reports it as a failure).
set -uo pipefail
PYTHON=${PYTHON:-python3}
JOBS=${1:-2}
"$PYTHON" -m pytest -n "$JOBS" --dist loadfile -m "not serial"
first=$?
"$PYTHON" -m pytest -m serial
second=$?
for rc in "$first" "$second"; do
    if [ "$rc" -eq 5 ]; then
        echo "pytest collected no tests in one of the two runs" >&2
        exit 5
    fi
done
[ "$first" -ne 0 ] && exit "$first"
exit "$second"
