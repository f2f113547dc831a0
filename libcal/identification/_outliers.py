"""Gross-error rejection per pose: a redescending fit, then a studentised test with each pose's leverage.

The three stages (thresholds below, stated in every result's message):

1. **Robust fit.** Iteratively re-weighted least squares on the per-pose residual length ``ℓ_k``
   (whitened, so in units of σ): first Huber (convex, so the start does not matter), then
   Tukey's biweight (redescending: a gross error ends with weight 0, where Huber keeps a bounded
   but non-zero pull), each round with the robust scale ``σ̂ = 1.4826·MAD`` of the residual
   components. The rounds run on the Gauss–Newton model at the least-squares solution,
   ``r(δ) = r − J δ`` (the kinematics are evaluated once, not once a round: over the parameter
   changes an outlier causes the model is linear to far below σ), and the robust set is then
   read off the residuals of the kinematics at the robust solution.
2. **Studentised test.** With the inliers of the robust fit refitted by plain least squares,
   each pose's residual is tested against its own covariance: ``σ̂²(I − H_kk)`` for a pose in the
   fit, ``σ̂²(I + H_kk)`` for one outside it (a prediction), ``H_kk = J_k (JᵀJ)⁻¹ J_kᵀ`` its 3×3
   leverage block and ``σ̂²`` the inliers' variance factor. ``t_k = r_kᵀ V_k⁻¹ r_k`` is χ² with 3
   degrees of freedom for a good pose; ``t_k > χ²₃(1 − α)`` rejects it. Repeated until the set is
   stable.
3. **Refit** by plain least squares on the inliers (the caller's last solve).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.identification._solver import Solution

#: Huber threshold of the first robust rounds, in robust σ of the residual length.
HUBER_K = 2.0
#: Tukey biweight cut-off on the residual length, in robust σ per axis (weight 0 beyond).
TUKEY_C = 6.0
#: False-rejection probability per good pose of the studentised test.
OUTLIER_ALPHA = 1e-4


def chi2_3_quantile(alpha: float) -> float:
    """The χ² quantile with 3 degrees of freedom that is exceeded with probability ``alpha``.

    Its survival function is closed-form, ``erfc(√(x/2)) + √(2x/π)·exp(−x/2)``, so bisection on
    it needs no scipy.stats at import (which would cost every command its start-up).
    """
    lo, hi = 0.0, 200.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.erfc(math.sqrt(mid / 2)) + math.sqrt(2 * mid / math.pi) * math.exp(-mid / 2) > alpha:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


#: The test's threshold on ``t_k`` (χ², 3 degrees of freedom, 1 − α): 21.11.
OUTLIER_CHI2 = chi2_3_quantile(OUTLIER_ALPHA)
#: Rounds of each robust loss; rounds of the studentised test.
HUBER_ROUNDS, TUKEY_ROUNDS, TEST_ROUNDS = 3, 6, 5


@dataclass(frozen=True)
class PoseOutlier:
    """A pose left out of the fit as a gross error.

    Attributes
    ----------
    index : the pose's index in the observations.
    residual : its residual length at the final fit, mm (measured minus predicted centre in {S}).
    statistic : its studentised statistic ``t_k`` (χ², 3 dof) against :data:`OUTLIER_CHI2`.
    reason : the test and its outcome, in words.
    """

    index: int
    residual: float
    statistic: float
    reason: str


def thresholds_note() -> str:
    """The thresholds in one phrase, for result messages."""
    return (
        f"outlier test: Huber then Tukey (c = {TUKEY_C:g} robust σ, MAD scale), studentised "
        f"χ²₃ > {OUTLIER_CHI2:.2f} (α = {OUTLIER_ALPHA:g} per pose)"
    )


def median(x: FloatArray) -> float:
    """The median of a finite 1-D array, as ``np.median`` computes it (the middle element, or the
    mean of the two middle ones, by partition) — without it: its first call imports ``numpy.ma``,
    a tenth of a second of every command's start-up."""
    n = len(x)
    if n % 2:
        return float(np.partition(x, n // 2)[n // 2])
    low, high = np.partition(x, (n // 2 - 1, n // 2))[n // 2 - 1 : n // 2 + 1]
    return float((low + high) / 2)


def robust_scale(rw: FloatArray) -> float:
    """``1.4826·MAD`` of the whitened residual components ``(3N,)``: σ per axis, robust to outliers."""
    return float(1.4826 * median(np.abs(rw - median(rw)))) + 1e-300


def robust_weights(rw: FloatArray, loss: str) -> FloatArray:
    """Per-row weights ``(3N,)`` of Huber or Tukey's biweight on each pose's residual length."""
    length = np.linalg.norm(rw.reshape(-1, 3), axis=1) / robust_scale(rw)
    if loss == "huber":
        w = np.minimum(1.0, HUBER_K * np.sqrt(3.0) / np.maximum(length, 1e-300))
    else:
        w = np.where(length < TUKEY_C, (1.0 - (length / TUKEY_C) ** 2) ** 2, 0.0)
    return np.asarray(np.repeat(w, 3))


def studentised_statistics(rw: FloatArray, Jw: FloatArray, inliers: np.ndarray) -> FloatArray:
    """``t_k`` (N,) of every pose from whitened residuals ``(3N,)`` and Jacobian ``(3N, p)``.

    ``inliers`` (N,) bool are the poses of the least-squares fit the residuals come from; its
    variance factor ``σ̂² = Σ_in r² / (3 n_in − p)`` scales every pose's covariance.
    """
    N, p = len(inliers), Jw.shape[1]
    Jb = Jw.reshape(N, 3, p)
    rb = rw.reshape(N, 3)
    A = Jb[inliers].reshape(-1, p)
    C = np.linalg.inv(A.T @ A)
    s2 = float(np.sum(rb[inliers] ** 2)) / max(3 * int(inliers.sum()) - p, 1)
    H = np.einsum("nip,njp->nij", Jb @ C, Jb)
    sign = np.where(inliers, -1.0, 1.0)[:, None, None]
    V = np.eye(3) + sign * H
    return np.asarray(np.einsum("ni,nij,nj->n", rb, np.linalg.inv(V), rb) / s2)


def outlier_flags(
    statistics: FloatArray, residual_lengths: FloatArray, inliers: np.ndarray
) -> tuple[PoseOutlier, ...]:
    """The rejected poses (``~inliers``), each with its residual (mm), statistic and reason."""
    return tuple(
        PoseOutlier(
            int(k),
            float(residual_lengths[k]),
            float(statistics[k]),
            f"gross error: residual {residual_lengths[k]:.3f} mm, studentised χ²₃ "
            f"{statistics[k]:.1f} > {OUTLIER_CHI2:.2f} (α = {OUTLIER_ALPHA:g})",
        )
        for k in np.flatnonzero(~inliers)
    )


@dataclass(frozen=True, eq=False)
class Rejection:
    """The inlier least-squares solution, which poses it used, their statistics, solver iterations."""

    solution: Solution
    inliers: np.ndarray
    statistics: FloatArray
    iterations: int


def linear_robust_fit(rw: FloatArray, A: FloatArray) -> FloatArray:
    """Stage 1 on the linear model ``r(δ) = rw − A δ``: Huber, then Tukey rounds; returns ``δ``.

    ``rw`` (3N,) are the whitened residuals and ``A`` (3N, p) the whitened Jacobian's free columns
    at the least-squares solution; each round solves the weighted normal equations in columns
    scaled to unit norm (mm and rad alike).
    """
    scale = np.sqrt(np.einsum("ij,ij->j", A, A)) + 1e-300
    As = A / scale
    delta = np.zeros(A.shape[1])
    for loss, rounds in (("huber", HUBER_ROUNDS), ("tukey", TUKEY_ROUNDS)):
        for _ in range(rounds):
            w = robust_weights(rw - As @ delta, loss)
            Aw = As * w[:, None]
            try:
                delta = np.linalg.solve(Aw.T @ As, Aw.T @ rw)
            except np.linalg.LinAlgError:
                root = np.sqrt(w)
                delta = np.linalg.lstsq(As * root[:, None], rw * root, rcond=None)[0]
    return np.asarray(delta / scale)


def reject_outliers(
    start: Solution,
    solve: Callable[[CellModel, FloatArray], Solution],
    whitened: Callable[[CellModel], tuple[FloatArray, FloatArray]],
    cols: np.ndarray,
) -> Rejection:
    """Stages 1–3 of the module from the plain least-squares solution ``start``.

    ``solve(model, row_weights (3N,))`` runs the weighted least-squares solve from ``model``;
    ``whitened(model)`` gives the whitened residuals ``(3N,)`` and Jacobian ``(3N, P)`` (all P
    parameter columns; ``cols`` are the free ones). The robust stage always runs (the plain fit
    cannot be trusted to show its outliers: least squares spreads them over the inliers); when it
    ends with every pose an inlier, ``start`` is returned untouched, so clean data give the plain
    least-squares result (and a test round with every pose in is ``start`` itself, not solved
    again).
    """
    rw, Jw = whitened(start.model)
    step = np.zeros(Jw.shape[1])
    step[cols] = linear_robust_fit(rw, Jw[:, cols])
    model, iterations = start.model.updated(step), 0
    inliers = robust_weights(whitened(model)[0], "tukey")[::3] > 0
    for _ in range(TEST_ROUNDS):
        sol = start if inliers.all() else solve(model, np.repeat(inliers, 3).astype(float))
        model, iterations = sol.model, iterations + sol.iterations
        rw, Jw = whitened(model)
        t = studentised_statistics(rw, Jw[:, cols], inliers)
        passed = t <= OUTLIER_CHI2
        if np.array_equal(passed, inliers):
            break
        inliers = passed
    else:
        sol = solve(model, np.repeat(inliers, 3).astype(float))
        iterations += sol.iterations
    if inliers.all():
        return Rejection(start, inliers, t, iterations)
    return Rejection(sol, inliers, t, iterations)
