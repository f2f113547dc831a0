"""Is a fit's residual consistent with the noise it should have? A two-sided χ² test, and the gate.

A calibration whose residuals are far larger than the declared (or expected) noise describes the
cell wrongly — a wrong robot model, a dropped joint reading, wrong units, gross outliers — however
well its optimiser converged; one whose residuals are far smaller has been given noise it does not
have, or has fitted noise. Either way its σ and its predictions are not to be believed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array
from libcal.identification import CalibrationResult
from libcal.identification._chi2 import chi2_cdf_sf

#: Default two-sided significance of :func:`chi2_consistency`: a consistent fit is called
#: inconsistent once in a thousand runs.
CHI2_ALPHA = 1e-3


@dataclass(frozen=True)
class Consistency:
    """The χ² test of a fit's residuals against a noise model.

    Attributes
    ----------
    chi2 : ``Σ rᵢᵀ Σᵢ⁻¹ rᵢ`` over the N poses (dimensionless).
    dof : ``3N − k``, k the number of estimated parameters.
    reduced_chi2 : ``chi2 / dof`` (1 when the residuals are as large as the noise says).
    p_value : two-sided tail probability, ``2·min(F(χ²), 1 − F(χ²))`` of the χ²(dof) law, in [0, 1].
    alpha : the significance the verdict was made at.
    consistent : ``p_value ≥ alpha``.
    message : the verdict in words.
    """

    chi2: float
    dof: int
    reduced_chi2: float
    p_value: float
    alpha: float
    consistent: bool
    message: str


def _covariances(noise: FloatArray | float, n: int) -> FloatArray:
    """``noise`` as (N, 3, 3) covariances: a σ (mm, per axis), N σ, or (N, 3, 3) covariances mm²."""
    arr = np.asarray(noise, dtype=np.float64)
    if arr.ndim == 0 or arr.shape == (n,):
        sigma = np.broadcast_to(arr, (n,))
        if np.any(~np.isfinite(sigma)) or np.any(sigma <= 0):
            raise ValueError(f"noise: σ must be finite and positive mm, got {np.min(sigma)}")
        return sigma[:, None, None] ** 2 * np.eye(3)
    cov = as_array(arr, (n, 3, 3), "noise")
    if np.any(np.linalg.eigvalsh(0.5 * (cov + np.swapaxes(cov, 1, 2)))[:, 0] <= 0):
        raise ValueError("noise: every covariance must be positive definite")
    return cov


def chi2_consistency(
    residuals: FloatArray,
    noise: FloatArray | float,
    n_parameters: int,
    *,
    alpha: float = CHI2_ALPHA,
) -> Consistency:
    """Test whether residuals ``(N, 3)`` mm are as large as the noise says, either way.

    Under a right model and right noise, the whitened residual sum ``χ² = Σ rᵢᵀ Σᵢ⁻¹ rᵢ`` of a
    least-squares fit of k parameters to 3N coordinates follows χ²(3N − k) (to first order in
    the model's curvature). The p-value is two-sided, so that both a misfit (too large: a wrong
    model, wrong units, outliers, noise under-declared) and noise over-declared or fitted (too
    small) are reported.

    Parameters
    ----------
    residuals : (N, 3) measured minus predicted centre in {S}, mm.
    noise : per-axis σ of each residual, mm — a scalar for all poses, (N,) per pose — or the
        (N, 3, 3) covariances, mm².
    n_parameters : k, the number of estimated parameters (``len(result.identified)``).
    alpha : two-sided significance in (0, 1); :data:`CHI2_ALPHA` by default.

    Raises
    ------
    ValueError
        Shapes that disagree, a σ ≤ 0 or a covariance that is not positive definite, ``alpha``
        outside (0, 1), or no degrees of freedom left (3N ≤ k).
    """
    r = as_array(residuals, (None, 3), "residuals")
    n = len(r)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha: must lie in (0, 1), got {alpha}")
    dof = 3 * n - int(n_parameters)
    if n_parameters < 0 or dof < 1:
        raise ValueError(
            f"n_parameters: {n_parameters} parameters leave no degrees of freedom in {3 * n} residuals"
        )
    cov = _covariances(noise, n)
    chi2 = float(np.einsum("ni,ni->", r, np.linalg.solve(cov, r[:, :, None])[:, :, 0]))
    lower, upper = chi2_cdf_sf(chi2, dof)  # not scipy.stats: a second of every command's start
    p = min(1.0, 2.0 * min(lower, upper))
    consistent = p >= alpha
    reduced = chi2 / dof
    if consistent:
        message = (
            f"χ² {chi2:.4g} on {dof} dof (reduced {reduced:.3g}) is consistent with the noise "
            f"(p = {p:.2g} ≥ {alpha:g})"
        )
    else:
        side = "larger" if upper < lower else "smaller"
        message = (
            f"χ² {chi2:.4g} on {dof} dof (reduced {reduced:.3g}, RMS {np.sqrt(reduced):.3g}× the noise): "
            f"the residuals are {side} than the noise allows (two-sided p = {p:.2g} < {alpha:g})"
        )
    return Consistency(chi2, dof, reduced, p, alpha, consistent, message)


@dataclass(frozen=True)
class GateReason:
    """Why a fit is not to be believed: a short name and the reason in words."""

    name: str
    message: str


def fit_gate(result: CalibrationResult, consistency: Consistency | None) -> tuple[GateReason, ...]:
    """The reasons a calibration must not be believed (empty: GO).

    Each check is one entry of the list below; one more check is one more line.

    - ``not-converged``: an iterated method's own stopping rule was not met (the one-step methods
      have none: ``result.iterated`` False; their fit is judged by χ² alone).
    - ``chi2-inconsistent``: the residuals disagree with the noise (:func:`chi2_consistency`);
      not checked when ``consistency`` is None.
    """
    reasons = [
        None
        if result.converged or not result.iterated
        else GateReason("not-converged", f"the fit did not converge: {result.message}"),
        None
        if consistency is None or consistency.consistent
        else GateReason("chi2-inconsistent", consistency.message),
    ]
    return tuple(r for r in reasons if r is not None)
