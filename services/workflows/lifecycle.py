"""Calibrations over their life: re-checking against fresh scans, comparing two of them."""

from __future__ import annotations

import numpy as np

from libcal import CellModel, FloatArray, MeasurementVolume
from libcal.identification import CalibrationResult
from libcal.planning import physical_poses
from libcal.verification import CalibrationComparison, Recheck, compare_calibrations, noise_sigma, recheck
from services.io import CalibrationData
from services.workflows._checks import require_same_robot


def recheck_data(
    result: CalibrationResult, data: CalibrationData, *, alpha: float = 0.01, sigma: float | None = None
) -> tuple[Recheck, float]:
    """Re-check ``result`` on fresh scans ``data``; returns the test and the noise σ (mm) it assumed.

    ``sigma`` defaults to the noise estimated from ``result``'s own residuals.
    """
    require_same_robot(result, data.observations.q, "dataset")
    s = noise_sigma(result) if sigma is None else sigma
    return recheck(result, data.observations.q, data.observations.centres_S, sigma=s, alpha=alpha), s


def workspace_poses(nominal: CellModel, n: int, seed: int) -> FloatArray:
    """``n`` physical poses ``(n, joints)`` rad: the sphere inside the default measurement volume."""
    return physical_poses(nominal, MeasurementVolume(), n, np.random.default_rng(seed))


def compare_results(
    a: CalibrationResult, b: CalibrationResult, *, poses: int = 200, seed: int = 0
) -> tuple[CalibrationComparison, str]:
    """``b`` against ``a`` over :func:`workspace_poses` of ``a``'s prior; also the workspace in words."""
    q = workspace_poses(a.prior, poses, seed)
    description = f"{poses} physical poses (sphere inside the default measurement volume), seed {seed}"
    return compare_calibrations(a, b, q), description
