"""The fit's own go/no-go: converged, and residuals consistent with the declared or expected noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal import FloatArray
from libcal.identification import CalibrationResult, ScanFits
from libcal.noise import repeatability_sigma
from libcal.verification import CHI2_ALPHA, Consistency, GateReason, chi2_consistency, fit_gate

#: The project's scanner: per-axis σ of a fitted sphere centre, mm.
DEFAULT_CENTRE_SIGMA = 0.015
#: The project's robot: ISO 9283 repeatability RP, mm.
DEFAULT_REPEATABILITY = 0.11


@dataclass(frozen=True)
class FitVerdict:
    """Whether to believe a fit, and why not.

    Attributes
    ----------
    reasons : every reason not to (empty: GO); see :func:`libcal.verification.fit_gate`.
    consistency : the χ² test, or None when the residuals leave no degrees of freedom.
    noise : what the residuals were tested against, in words.
    """

    reasons: tuple[GateReason, ...]
    consistency: Consistency | None
    noise: str

    @property
    def go(self) -> bool:
        """No reason not to believe the fit."""
        return not self.reasons


def expected_sigma(centre_sigma: float, repeatability: float) -> float:
    """Per-axis σ (mm) of a centre residual: scanner σ and the robot's scatter (ISO 9283 RP → σ)."""
    if centre_sigma < 0:
        raise ValueError(f"centre_sigma: must be ≥ 0 mm, got {centre_sigma}")
    return float(np.hypot(centre_sigma, repeatability_sigma(repeatability)))


def judge_fit(
    result: CalibrationResult,
    centre_cov: FloatArray | None,
    *,
    centre_sigma: float = DEFAULT_CENTRE_SIGMA,
    repeatability: float = DEFAULT_REPEATABILITY,
    alpha: float = CHI2_ALPHA,
) -> FitVerdict:
    """Judge ``result``: its residuals against ``centre_cov`` (N, 3, 3) mm² when the data declares
    it, else against the expected per-axis σ of :func:`expected_sigma`. Poses the fit left out as
    gross errors (``result.outliers``) are not part of the fit, so not of its χ² either.

    Raises
    ------
    ValueError
        A negative σ or RP, or an ``alpha`` outside (0, 1).
    """
    k = len(result.identified)
    if centre_cov is not None:
        noise: FloatArray | float = centre_cov
        words = "the declared centre covariance (centre_cov)"
    else:
        noise = expected_sigma(centre_sigma, repeatability)
        words = (
            f"σ {noise:.4g} mm per axis expected (scanner {centre_sigma:g} mm, robot RP "
            f"{repeatability:g} mm → {repeatability_sigma(repeatability):.4g} mm)"
        )
    inliers = np.ones(len(result.residuals), dtype=bool)
    inliers[[o.index for o in result.outliers]] = False
    if centre_cov is not None:
        noise = np.asarray(centre_cov)[inliers]
    if result.outliers:
        words += f"; {len(result.outliers)} pose(s) left out as gross errors"
    consistency = None
    if 3 * int(inliers.sum()) > k and (centre_cov is not None or noise > 0):
        consistency = chi2_consistency(result.residuals[inliers], noise, k, alpha=alpha)
    return FitVerdict(fit_gate(result, consistency), consistency, words)


def scan_centre_cov(scans: ScanFits, repeatability: float) -> FloatArray:
    """(K, 3, 3) mm² covariance of the accepted scans' fitted centres plus the robot's scatter —
    the weights libcal's two-stage ``calibrate_from_scans`` used, for :func:`judge_fit`."""
    fits = [scans.fits[j] for j in np.flatnonzero(scans.accepted)]
    cov = np.array([f.centre_cov for f in fits if f is not None]).reshape(-1, 3, 3)
    return cov + repeatability_sigma(repeatability) ** 2 * np.eye(3)
