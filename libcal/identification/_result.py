"""The result object every calibration method returns."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.identification._identifiability import FixedParameter
from libcal.identification._outliers import PoseOutlier
from libcal.identification._weighting import CentreNoise, ComponentEstimate

if TYPE_CHECKING:
    from libcal.identification._choice import ParameterChoice
    from libcal.identification._data import Observations
    from libcal.identification._solver import Solution


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A calibrated cell and the figures that say how far to trust it.

    Attributes
    ----------
    method : ``"identified"``, ``"paper"`` or ``"reference-6"``.
    model : the calibrated :class:`CellModel` (DH table, ``T_S_B``, ``c_E``).
    prior : the model the calibration started from (nominal robot, initial ``T_S_B``).
    parameter_names : all ``4n + t + 9`` parameter names (t tilts β), in Jacobian column order.
    delta : (4n + t + 9,) calibrated minus prior: DH and β mm/rad, ``D_B`` twist (mm, rad) in {B}, c_E mm.
    std : (4n + t + 9,) one-σ uncertainty of ``delta``; NaN for parameters not estimated.
    identified : names of the estimated parameters.
    fixed : the parameters held at the prior, each with why.
    correlation : (k, k) correlation matrix of the identified parameters (empty if none).
    rank : numerical rank of the column-scaled Jacobian over the free parameters (not held).
    condition_number : of the column-scaled Jacobian over the identified parameters.
    residuals : (N, 3) measured minus predicted centre in {S}, mm, per observation (outliers too).
    rms : root-mean-square of the residual vector lengths over the poses fitted (not outliers), mm.
    iterations : solver iterations (1 for one-step methods).
    converged : whether the method's own stopping rule was met.
    message : what happened, in words.
    outliers : the poses rejected as gross errors (left out of the fit), each with its residual
        and reason; empty when none were found or the test was off.
    iterated : False for the one-step methods (``paper``, ``reference-6``): they have no stopping
        rule, so ``converged`` is False and means "not iterated", not "failed".
    expected_holdout_rms : the Cramér–Rao bound on the held-out RMS prediction error (against the
        true centres) at poses like those fitted, mm: ``sqrt(mean_k tr(J_k Σ J_kᵀ))`` over the
        fitted poses, Σ the parameter covariance (from the given centre covariances, or with
        ``σ̂²`` from the residuals). NaN when the method gives no covariance.
    noise_known : whether the fit was whitened by a covariance — given (``centre_cov``, or both
        noise components) or from estimated components (``noise``) — so that ``sigma2`` is χ²/dof
        (≈ 1 for a good fit); False: equal weights, ``sigma2`` is σ̂² per axis, mm².
    sigma2 : the variance factor of the fit (see ``noise_known``); NaN for one-step methods.
    noise : the noise components the poses were weighted by (given or estimated), or None.
    noise_estimate : how the components not given were estimated (rounds, convergence, a
        component held at 0), or None when none was estimated.
    """

    method: str
    model: CellModel
    prior: CellModel
    parameter_names: tuple[str, ...]
    delta: FloatArray
    std: FloatArray
    identified: tuple[str, ...]
    fixed: tuple[FixedParameter, ...]
    correlation: FloatArray
    rank: int
    condition_number: float
    residuals: FloatArray
    rms: float
    iterations: int
    converged: bool
    message: str
    outliers: tuple[PoseOutlier, ...] = ()
    iterated: bool = True
    expected_holdout_rms: float = math.nan
    noise_known: bool = False
    sigma2: float = math.nan
    noise: CentreNoise | None = None
    noise_estimate: ComponentEstimate | None = None

    @property
    def residual_norms(self) -> FloatArray:
        """Per-observation residual lengths ``(N,)`` mm."""
        return np.asarray(np.linalg.norm(self.residuals, axis=1))


def assemble_result(
    method: str,
    prior: CellModel,
    choice: ParameterChoice,
    solution: Solution,
    residuals: FloatArray,
    s2: float,
    dof: int,
    iterations: int,
    *,
    inliers: np.ndarray | None = None,
    noise_known: bool = False,
    J_mm: FloatArray | None = None,
) -> CalibrationResult:
    """The result of an iterated method from its solution: σ from ``s2·H⁻¹``, deltas, figures.

    ``residuals`` are the per-observation centre residuals (N, 3) mm to report; ``s2`` the
    variance factor of the covariance (1 when the measurement covariance was known); ``inliers``
    (N,) bool the poses fitted (default all), over which ``rms`` is taken; ``noise_known`` whether
    ``s2`` is 1 by a given covariance (else σ̂², mm²); ``J_mm`` (N, 3, P) the un-whitened centre
    Jacobian at the solution, for :attr:`CalibrationResult.expected_holdout_rms` over the fitted
    poses (NaN without it).
    """
    from libcal.identification._solver import covariance_figures
    from libcal.identification._totals import model_delta

    names = prior.parameter_names()
    used = residuals if inliers is None else residuals[inliers]
    std_k, corr, condition = covariance_figures(solution.equations.H, s2)
    std = np.full(len(names), np.nan)
    std[choice.cols] = std_k
    message = (
        f"converged in {iterations} iterations"
        if solution.converged
        else f"stopped after {iterations} iterations without meeting the tolerance"
    )
    fit = solution.equations.cost / dof
    message += f"; {len(choice.cols)} of {len(names)} parameters identified, " + (
        f"χ²/dof {fit:.3g}"
        if noise_known
        else f"σ̂² {fit:.3g} mm² (σ̂ {np.sqrt(fit):.4f} mm; no covariance given)"
    )
    expected = math.nan
    if J_mm is not None:
        Jk = J_mm[:, :, choice.cols] if inliers is None else J_mm[inliers][:, :, choice.cols]
        cov = s2 * np.linalg.inv(solution.equations.H)
        expected = float(np.sqrt(np.mean(np.einsum("nip,nip->n", Jk @ cov, Jk))))
        message += f"; expected held-out RMS (Cramér–Rao, these poses) {expected:.4f} mm"
    return CalibrationResult(
        method=method,
        model=solution.model,
        prior=prior,
        parameter_names=tuple(names),
        delta=model_delta(prior, solution.model),
        std=std,
        identified=choice.free,
        fixed=choice.fixed,
        correlation=corr,
        rank=choice.rank,
        condition_number=condition,
        residuals=residuals,
        rms=float(np.sqrt(np.mean(np.sum(used**2, axis=1)))),
        iterations=iterations,
        converged=solution.converged,
        message=message,
        expected_holdout_rms=expected,
        noise_known=noise_known,
        sigma2=float(fit),
    )


def one_step_result(
    method: str,
    prior: CellModel,
    model: CellModel,
    obs: Observations,
    *,
    identified: tuple[str, ...],
    fixed: tuple[FixedParameter, ...],
    rank: int,
    condition_number: float,
    message: str,
) -> CalibrationResult:
    """The result of a closed-form or one-step method: no covariance, residuals on ``obs``.

    ``converged`` is False and ``iterated`` False: there is no stopping rule to have met.
    """
    from libcal.identification._totals import model_delta

    names = prior.parameter_names()
    residuals = obs.centres_S - model.predict_centres(obs.q)
    return CalibrationResult(
        method=method,
        model=model,
        prior=prior,
        parameter_names=tuple(names),
        delta=model_delta(prior, model),
        std=np.full(len(names), np.nan),
        identified=identified,
        fixed=fixed,
        correlation=np.zeros((0, 0)),
        rank=rank,
        condition_number=condition_number,
        residuals=residuals,
        rms=float(np.sqrt(np.mean(np.sum(residuals**2, axis=1)))),
        iterations=1,
        converged=False,
        message=f"not iterated: {message}",
        iterated=False,
    )
