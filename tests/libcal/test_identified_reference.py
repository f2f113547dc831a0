"""The solver's speed-up (issue 16) leaves its results as they were: against the file written by
the previous implementation (``tests/libcal/data/make_identified_reference.py``), to 1e-9."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from libcal.identification import calibrate_identified
from libcal.simulation import paper_cell

DATA = Path(__file__).parent / "data"
_spec = importlib.util.spec_from_file_location(
    "make_identified_reference", DATA / "make_identified_reference.py"
)
assert _spec is not None and _spec.loader is not None
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

EXPECTED = json.loads((DATA / "identified_reference.json").read_text())
CASES = reference.cases()


@pytest.mark.parametrize("name", sorted(CASES))
def test_results_are_those_of_the_previous_implementation(name: str) -> None:
    obs, kwargs = CASES[name]
    _, nominal = paper_cell()
    got = reference.summary(calibrate_identified(obs, nominal, **kwargs))
    want = EXPECTED[name]
    assert got["identified"] == want["identified"]
    assert got["outliers"] == want["outliers"]
    np.testing.assert_allclose(got["delta"], want["delta"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["residuals"], want["residuals"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["std"], want["std"], rtol=1e-9, atol=1e-12)
    assert got["rms"] == pytest.approx(want["rms"], rel=1e-9)
    if want["noise"] is None:
        assert got["noise"] is None
    else:
        np.testing.assert_allclose(got["noise"], want["noise"], rtol=1e-9)
