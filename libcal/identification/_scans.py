"""Calibration from raw sphere scans: two-stage (fitted centres) or direct (all points at once)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from libcal._threads import one_blas_thread
from libcal._validation import FloatArray, as_batch
from libcal.cell import CellModel
from libcal.fitting import ScannerNoise, SphereAcceptance, SphereFit, fit_sphere
from libcal.identification._choice import ParameterChoice
from libcal.identification._data import Observations
from libcal.identification._identified import calibrate_identified
from libcal.identification._result import CalibrationResult, assemble_result
from libcal.identification._solver import NormalEquations, System, levenberg_marquardt
from libcal.kinematics import sphere_centre_jacobian
from libcal.noise import repeatability_sigma

Approach = Literal["two-stage", "direct"]

#: Fewest accepted scans a calibration takes (26 parameters, 3 equations a scan, with margin).
MIN_ACCEPTED_SCANS = 12

#: Stopping tolerance of the direct solve (relative scaled step).
DIRECT_TOLERANCE = 1e-7


@dataclass(frozen=True)
class ScanRejection:
    """A scan left out of the calibration, and why."""

    index: int
    reason: str


@dataclass(frozen=True, eq=False)
class ScanFits:
    """Every scan's sphere fit (None where the cloud could not be fitted at all) and verdict."""

    fits: tuple[SphereFit | None, ...]
    accepted: np.ndarray
    rejected: tuple[ScanRejection, ...]


@dataclass(frozen=True, eq=False)
class ScanCalibration:
    """A calibration from raw scans: the result, and each scan's fit and verdict.

    ``result.residuals`` are per *accepted* scan, in the order of ``np.flatnonzero(accepted)``.
    """

    approach: str
    result: CalibrationResult
    scans: ScanFits

    @property
    def accepted(self) -> np.ndarray:
        """(N,) bool — which scans passed the sphere fit (the outlier scans among them too)."""
        return self.scans.accepted

    def outlier_scans(self) -> tuple[ScanRejection, ...]:
        """The accepted scans the calibration left out as gross errors, by scan number, with why."""
        used = np.flatnonzero(self.scans.accepted)
        return tuple(ScanRejection(int(used[o.index]), o.reason) for o in self.result.outliers)


def fit_scans(
    clouds: Sequence[FloatArray],
    rng: np.random.Generator,
    *,
    radius: float = 30.0,
    acceptance: SphereAcceptance | None = None,
    noise: ScannerNoise | None = None,
) -> ScanFits:
    """Fit the criterion sphere to each cloud ``(M_j, 3)`` mm in {S}; judge each one.

    ``noise``, the scanner's noise model when it is declared, weights every fit by it
    (:func:`~libcal.fitting.fit_sphere`); None (the default) fits with equal weights.

    A cloud that cannot be fitted (empty, NaN, planar, …) is rejected with the fitter's message;
    one whose fit misses the acceptance thresholds with the verdict's reason. Nothing raises for
    a single bad scan: the calibration goes on with the others.
    """
    fits: list[SphereFit | None] = []
    rejected: list[ScanRejection] = []
    for j, cloud in enumerate(clouds):
        try:
            fit = fit_sphere(cloud, rng, radius=radius, acceptance=acceptance, noise=noise)
        except ValueError as exc:
            fits.append(None)
            rejected.append(ScanRejection(j, str(exc)))
            continue
        fits.append(fit)
        if not fit.accepted:
            rejected.append(ScanRejection(j, fit.reason))
    accepted = np.array([f is not None and f.accepted for f in fits], dtype=bool)
    return ScanFits(tuple(fits), accepted, tuple(rejected))


def _point_system(
    q: FloatArray,
    points: FloatArray,
    scan_of: np.ndarray,
    starts: np.ndarray,
    radius: float,
    cols: np.ndarray,
) -> System:
    """Normal equations of ``Σ (|p − c_S,j(θ)| − R)²`` over all points, per scan in 3×3 blocks.

    ``∂r/∂θ = −uᵀ ∂c/∂θ`` with u the unit vector from the predicted centre to the point, so
    ``JᵀJ = Σ_j J_jᵀ (Σ u uᵀ) J_j`` and ``Jᵀr = −Σ_j J_jᵀ Σ u r``: the cost is linear in the
    number of points, the algebra in the number of scans.
    """

    def system(model: CellModel) -> NormalEquations:
        c, J = sphere_centre_jacobian(model.robot, q, model.T_S_B, model.c_E)
        d = points - c[scan_of]
        dist = np.linalg.norm(d, axis=1)
        u = d / dist[:, None]
        r = dist - radius
        UU = np.add.reduceat(u[:, :, None] * u[:, None, :], starts, axis=0)
        Ur = np.add.reduceat(u * r[:, None], starts, axis=0)
        Jc = J[:, :, cols]
        H = np.einsum("nip,nij,njq->pq", Jc, UU, Jc)
        g = np.einsum("nip,ni->p", Jc, Ur)
        return NormalEquations(float(r @ r), H, g)

    return system


@one_blas_thread
def calibrate_from_scans(
    q: FloatArray,
    clouds: Sequence[FloatArray],
    prior: CellModel,
    rng: np.random.Generator,
    *,
    approach: Approach = "two-stage",
    radius: float = 30.0,
    repeatability: float = 0.11,
    acceptance: SphereAcceptance | None = None,
    noise: ScannerNoise | None = None,
    scans: ScanFits | None = None,
    fix: Sequence[str] = (),
    outlier_rejection: bool = True,
    max_iterations: int = 50,
    tolerance: float = 1e-10,
) -> ScanCalibration:
    """Calibrate from one raw scan per pose: joint readings ``q`` (N, n) rad, clouds in {S} mm.

    Every scan is fitted and judged (:func:`fit_scans`) unless ``scans`` gives those fits
    already (then ``rng``, ``radius``, ``acceptance`` and ``noise`` are not used for fitting);
    the accepted ones are used. ``noise`` (the scanner's declared noise model) weights the sphere
    fits; the direct approach's point residuals stay unweighted.

    ``"two-stage"``: the fitted centres go to :func:`calibrate_identified`, each weighted by its
    fit covariance plus the robot's repeatability scatter (``repeatability`` is the ISO 9283 RP in
    mm; without it the µm-level fit covariances would claim a precision the robot does not have).

    ``"direct"``: all inlier points of all accepted scans in one problem, residual
    ``|p − c_S,j| − R`` with the known radius, started from the two-stage solution. Its σ are from
    the point residuals alone, so they ignore the robot's scatter and come out optimistic.

    ``outlier_rejection`` (default on) tests the fitted centres of whole scans for gross errors
    (a scan whose sphere fit passed but whose centre is millimetres off — a wrong fit, a robot
    that had not settled): those scans are ``result.outliers`` (indices into the accepted scans,
    :meth:`ScanCalibration.outlier_scans` gives the scan numbers) and left out of both approaches.

    Raises
    ------
    ValueError
        ``q`` and ``clouds`` disagree in length, or too few scans are accepted (the message lists
        the rejection reasons).
    """
    q = as_batch(q, (prior.robot.n_joints,), "q")
    if len(clouds) != len(q):
        raise ValueError(f"clouds: {len(clouds)} clouds for {len(q)} poses; give one per pose")
    if approach not in ("two-stage", "direct"):
        raise ValueError(f"approach: unknown {approach!r}; choose 'two-stage' or 'direct'")
    if scans is None:
        scans = fit_scans(clouds, rng, radius=radius, acceptance=acceptance, noise=noise)
    elif len(scans.fits) != len(q):
        raise ValueError(f"scans: {len(scans.fits)} fits for {len(q)} poses; give one per pose")
    used = np.flatnonzero(scans.accepted)
    if len(used) < MIN_ACCEPTED_SCANS:
        reasons = "; ".join(f"scan {r.index}: {r.reason}" for r in scans.rejected[:5])
        raise ValueError(
            f"clouds: only {len(used)} of {len(q)} scans were accepted, too few to calibrate. {reasons}"
        )
    fits = [scans.fits[j] for j in used]
    centres = np.array([f.centre for f in fits if f is not None])
    s_robot = repeatability_sigma(repeatability)
    cov = np.array([f.centre_cov for f in fits if f is not None]) + s_robot**2 * np.eye(3)
    two_stage = calibrate_identified(
        Observations(q[used], centres, centre_cov=cov),
        prior,
        fix=fix,
        outlier_rejection=outlier_rejection,
        max_iterations=max_iterations,
        tolerance=tolerance,
    )
    if approach == "two-stage":
        return ScanCalibration("two-stage", two_stage, scans)

    gross = {o.index for o in two_stage.outliers}
    kept = np.array([k not in gross for k in range(len(used))], dtype=bool)
    pts = [
        np.asarray(clouds[int(j)], dtype=np.float64)[f.inliers]
        for k, (j, f) in enumerate(zip(used, fits, strict=True))
        if f is not None and kept[k]
    ]
    counts = np.array([len(p) for p in pts])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    scan_of = np.repeat(np.arange(len(pts)), counts)
    points = np.concatenate(pts)
    # The two-stage choice, not a new analysis: at the calibrated model nearly parallel axes are
    # no longer exactly parallel, and their offsets would pass the rank test by a hair.
    choice = ParameterChoice.of_result(two_stage)
    system = _point_system(q[used[kept]], points, scan_of, starts, radius, choice.cols)
    # From the two-stage solution Gauss–Newton needs a few steps; the tolerance is looser than
    # for centres because a cost summed over millions of points cannot resolve 1e-10 steps.
    sol = levenberg_marquardt(
        two_stage.model, system, choice.cols, max_iterations=max_iterations, tolerance=DIRECT_TOLERANCE
    )
    dof = max(len(points) - len(choice.cols), 1)
    residuals = centres - sol.model.predict_centres(q[used])
    _, J_mm = sphere_centre_jacobian(sol.model.robot, q[used], sol.model.T_S_B, sol.model.c_E)
    result = assemble_result(
        "direct",
        prior,
        choice,
        sol,
        residuals,
        sol.equations.cost / dof,
        dof,
        sol.iterations,
        inliers=kept,
        J_mm=J_mm,
    )
    return ScanCalibration("direct", replace(result, outliers=two_stage.outliers), scans)
