"""Calibrating and judging a dataset of raw scans: fit every scan, use the accepted ones.

The RANSAC samples of the sphere fits come from ``default_rng(FIT_SEED)``, so the same dataset
always gives the same fits, verdicts and result.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from libcal import CellModel, FloatArray, Joints, Points3
from libcal.fitting import ScannerNoise
from libcal.identification import (
    MIN_ACCEPTED_SCANS,
    CalibrationResult,
    Observations,
    ScanFits,
    calibrate_from_scans,
    calibrate_identified,
    fit_scans,
    linear_initial_model,
)
from libcal.noise import repeatability_sigma
from libcal.verification import PaperMetrics, paper_metrics
from schemas.calibration import RejectedScan, ScanApproach, ScanRecord
from services.io import CalibrationData, ScanData

#: Seed of the generator behind the RANSAC samples of every sphere fit.
FIT_SEED = 0
#: The seed paper's Section IV-A figures (mm): e and e_std before and after its calibration.
PAPER_IV_A = {"before": (0.1493, 0.0789), "after": (0.0466, 0.0254)}
#: Label of the paper-metrics row of the nominal robot with only T_S_B and c_E fitted.
HAND_EYE_ONLY = "hand-eye only: nominal DH"


@dataclass(frozen=True, eq=False)
class FittedScans:
    """Every scan of a dataset fitted and judged.

    Attributes
    ----------
    fits : libcal's fits and verdicts, one per scan.
    rejected : the scans left out, with the file's problem or the fit's reason.
    used : (K,) indices of the accepted scans.
    centres_S : (K, 3) their fitted centres in {S}, mm.
    centre_cov : (K, 3, 3) mm², fit covariance plus the robot's repeatability scatter.
    sphere_points : K clouds (M_j, 3) in {S}, mm: each accepted scan's inliers.
    """

    fits: ScanFits
    rejected: tuple[RejectedScan, ...]
    used: np.ndarray
    centres_S: FloatArray
    centre_cov: FloatArray
    sphere_points: tuple[FloatArray, ...]


def _judged(data: ScanData, scans: ScanFits, repeatability: float) -> FittedScans:
    """:class:`FittedScans` of libcal's ``scans``, a file's problem replacing the fitter's reason."""
    rejected = tuple(
        RejectedScan(
            id=data.ids[r.index],
            cloud=data.cloud_files[r.index],
            reason=data.unreadable.get(r.index, r.reason),
        )
        for r in scans.rejected
    )
    used = np.flatnonzero(scans.accepted)
    fits = [f for f in (scans.fits[j] for j in used) if f is not None]
    s = repeatability_sigma(repeatability)
    return FittedScans(
        fits=scans,
        rejected=rejected,
        used=used,
        centres_S=np.array([f.centre for f in fits]).reshape(-1, 3),
        centre_cov=np.array([f.centre_cov + s**2 * np.eye(3) for f in fits]).reshape(-1, 3, 3),
        sphere_points=tuple(data.clouds[j][f.inliers] for j, f in zip(used, fits, strict=True)),
    )


def fit_dataset_scans(
    data: ScanData, repeatability: float = 0.11, noise: ScannerNoise | None = None
) -> FittedScans:
    """Fit the criterion sphere (the dataset's diameter) to every scan of ``data`` and judge it.

    ``repeatability`` (ISO 9283 RP, mm) is the robot's scatter added to each centre's covariance;
    ``noise``, the scanner's declared noise model, weights each fit by it (None: equal weights).
    """
    fits = fit_scans(
        data.clouds, np.random.default_rng(FIT_SEED), radius=data.sphere_diameter / 2, noise=noise
    )
    return _judged(data, fits, repeatability)


def rejection_lines(rejected: Sequence[RejectedScan]) -> list[str]:
    """One line per rejected scan: ``<id> (<cloud>): <reason>``."""
    return [f"{r.id} ({r.cloud}): {r.reason}" for r in rejected]


def _require_enough(fitted: FittedScans, n: int) -> None:
    if len(fitted.used) < MIN_ACCEPTED_SCANS:
        reasons = "; ".join(rejection_lines(fitted.rejected[:5]))
        raise ValueError(
            f"observations: only {len(fitted.used)} of {n} scans were accepted, at least "
            f"{MIN_ACCEPTED_SCANS} are needed. {reasons}"
        )


def centre_data(data: ScanData, fitted: FittedScans) -> CalibrationData:
    """The accepted scans as a dataset of centres: fitted centres in {S} with their covariance."""
    used = fitted.used
    return CalibrationData(
        robot=data.robot,
        observations=Observations(data.q[used], fitted.centres_S, fitted.centre_cov),
        ids=tuple(data.ids[j] for j in used),
        sphere_diameter=data.sphere_diameter,
        T_B_E=None if data.T_B_E is None else data.T_B_E[used],
        prior=data.prior,
        metadata=data.metadata,
    )


@dataclass(frozen=True, eq=False)
class ScanCalibrationRun:
    """A calibration from raw scans.

    ``result`` is fitted to the accepted scans (``ids``, in order); its method is ``identified``
    for both approaches (the same parameters, chosen the same way), and ``record`` says which
    approach was used and which scans were left out.
    """

    result: CalibrationResult
    ids: tuple[str, ...]
    fitted: FittedScans
    record: ScanRecord


def calibrate_scans(
    data: ScanData,
    approach: ScanApproach = "two-stage",
    *,
    repeatability: float = 0.11,
    fix: Sequence[str] = (),
    outlier_rejection: bool = True,
    noise: ScannerNoise | None = None,
) -> ScanCalibrationRun:
    """Fit every scan, then calibrate from the accepted ones (libcal's ``calibrate_from_scans``).

    ``noise`` (the scanner's declared noise model) weights the sphere fits; None fits unweighted.

    ``outlier_rejection`` (default on) leaves whole scans whose centre is a gross error out of
    the fit; they stay in ``ids`` and ``result.residuals`` and are listed in ``result.outliers``.

    The prior is the dataset's, or (none given) the closed-form guess of seed eq. (21–26) and
    eq. (3) from the fitted centres on the nominal robot.

    Raises
    ------
    ValueError
        Fewer than :data:`MIN_ACCEPTED_SCANS` scans accepted (the message names the first rejected ones
        and why), or what the solver refuses.
    """
    fitted = fit_dataset_scans(data, repeatability, noise)
    _require_enough(fitted, len(data.q))
    prior = data.prior or linear_initial_model(
        CellModel(data.robot, np.eye(4), np.zeros(3)),
        Observations(data.q[fitted.used], fitted.centres_S),
    )
    sc = calibrate_from_scans(
        data.q,
        data.clouds,
        prior,
        np.random.default_rng(FIT_SEED),
        approach=approach,
        radius=data.sphere_diameter / 2,
        repeatability=repeatability,
        scans=fitted.fits,
        fix=fix,
        outlier_rejection=outlier_rejection,
    )
    record = ScanRecord(
        approach=approach, repeatability=repeatability, scans=len(data.q), rejected=fitted.rejected
    )
    return ScanCalibrationRun(
        result=dataclasses.replace(sc.result, method="identified"),
        ids=tuple(data.ids[j] for j in fitted.used),
        fitted=fitted,
        record=record,
    )


def scan_metrics(model: CellModel, data: ScanData, fitted: FittedScans) -> PaperMetrics:
    """The seed's Section IV-A figures of ``model`` on the accepted scans' inliers (mm)."""
    q = data.q[fitted.used]
    return paper_metrics(model, q, fitted.sphere_points, fitted.centres_S, d_given=data.sphere_diameter)


@dataclass(frozen=True)
class PaperRow:
    """The seed's Section IV-A figures of one model, beside the paper's own e and e_std (or None)."""

    label: str
    metrics: PaperMetrics
    paper_e: float | None
    paper_std: float | None


def hand_eye_only(prior: CellModel, q: Joints, centres_S: Points3) -> CellModel | None:
    """``prior``'s robot with only ``T_S_B`` and ``c_E`` fitted to the centres ``centres_S`` ``(K, 3)``
    (mm, in {S}) at joint readings ``q`` ``(K, n)`` (rad): the fair uncalibrated-robot baseline.
    None when the poses are too few to fit those 9 parameters."""
    try:
        return calibrate_identified(Observations(q, centres_S), prior, estimate=[]).model
    except ValueError:
        return None


def paper_rows(
    result: CalibrationResult,
    data: ScanData,
    fitted: FittedScans,
    hand_eye: CellModel | None,
) -> tuple[PaperRow, ...]:
    """The paper's metrics on the accepted scans before and after calibration.

    Rows: the result's prior; :data:`HAND_EYE_ONLY` (nominal DH, ``T_S_B`` and ``c_E`` fitted to
    the fitted centres: the fair uncalibrated-robot baseline), left out when the scans are too
    few to fit those 9 parameters; the calibrated model. ``hand_eye``: that baseline as
    :func:`hand_eye_only` fitted it (None: too few scans, no row).
    """
    before, after = PAPER_IV_A["before"], PAPER_IV_A["after"]
    models = [("before: the result's prior", result.prior, before)]
    if hand_eye is not None:
        models.append((HAND_EYE_ONLY, hand_eye, before))
    models.append(("after: calibrated", result.model, after))
    return tuple(PaperRow(label, scan_metrics(m, data, fitted), *paper) for label, m, paper in models)
