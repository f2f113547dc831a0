"""The χ² distribution's cdf and survival function without scipy.stats (a second of start-up).

``P(χ²_ν ≤ x) = P(ν/2, x/2)``, the regularised lower incomplete gamma function, by its power
series below ``a + 1`` and Lentz's continued fraction for the upper one above (Press et al.,
*Numerical Recipes*, 3rd ed., §6.2: ``gser``/``gcf``); each side is computed directly where it is
the small one, so a tail probability keeps its relative accuracy (about 1e-14).
"""

from __future__ import annotations

import math

_EPS = 1e-16
_TINY = 1e-300
_MAX_TERMS = 100_000


def _lower_series(a: float, x: float) -> float:
    """``P(a, x)`` by its series (x < a + 1)."""
    term = total = 1.0 / a
    ap = a
    for _ in range(_MAX_TERMS):
        ap += 1.0
        term *= x / ap
        total += term
        if abs(term) < abs(total) * _EPS:
            break
    return total * math.exp(-x + a * math.log(x) - math.lgamma(a))


def _upper_fraction(a: float, x: float) -> float:
    """``Q(a, x) = 1 − P(a, x)`` by Lentz's continued fraction (x ≥ a + 1)."""
    b = x + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    for i in range(1, _MAX_TERMS):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = _TINY if abs(d) < _TINY else d
        c = b + an / c
        c = _TINY if abs(c) < _TINY else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS:
            break
    return math.exp(-x + a * math.log(x) - math.lgamma(a)) * h


def chi2_cdf_sf(x: float, dof: int) -> tuple[float, float]:
    """``(P(χ² ≤ x), P(χ² > x))`` for ``dof`` ≥ 1 degrees of freedom at ``x`` ≥ 0.

    Raises
    ------
    ValueError
        If ``dof`` < 1 or ``x`` is negative or not finite.
    """
    if dof < 1:
        raise ValueError(f"dof: expected degrees of freedom >= 1, got {dof}")
    if not (math.isfinite(x) and x >= 0.0):
        raise ValueError(f"x: expected a finite χ² value >= 0, got {x}")
    if x == 0.0:
        return 0.0, 1.0
    a, h = 0.5 * dof, 0.5 * x
    if h < a + 1.0:
        lower = _lower_series(a, h)
        return lower, 1.0 - lower
    upper = _upper_fraction(a, h)
    return 1.0 - upper, upper
