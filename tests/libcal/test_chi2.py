"""The χ² cdf/sf of libcal (no scipy.stats at start-up) against scipy.stats, which it replaces."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from libcal.identification._chi2 import chi2_cdf_sf


@pytest.mark.parametrize("dof", [1, 2, 3, 7, 30, 213, 2973])
def test_agrees_with_scipy_over_the_body_and_both_tails(dof: int) -> None:
    body = stats.chi2.ppf([1e-12, 1e-6, 0.01, 0.3, 0.5, 0.7, 0.99, 1 - 1e-6], dof).tolist()
    for x in [*body, float(stats.chi2.isf(1e-12, dof))]:
        lower, upper = chi2_cdf_sf(x, dof)
        assert lower == pytest.approx(float(stats.chi2.cdf(x, dof)), rel=1e-10, abs=1e-300)
        assert upper == pytest.approx(float(stats.chi2.sf(x, dof)), rel=1e-10, abs=1e-300)


def test_zero_and_hostile_inputs() -> None:
    assert chi2_cdf_sf(0.0, 5) == (0.0, 1.0)
    with pytest.raises(ValueError, match="dof: expected degrees of freedom >= 1, got 0"):
        chi2_cdf_sf(1.0, 0)
    with pytest.raises(ValueError, match=r"x: expected a finite χ² value >= 0, got -1\.0"):
        chi2_cdf_sf(-1.0, 3)
    with pytest.raises(ValueError, match="x: expected a finite χ² value >= 0, got nan"):
        chi2_cdf_sf(float(np.nan), 3)
