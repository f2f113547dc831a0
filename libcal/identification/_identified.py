"""The default method: Levenberg–Marquardt to convergence over the identifiable parameters."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Literal

import numpy as np

from libcal._threads import one_blas_thread
from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.identification._choice import choose_parameters, parameter_groups
from libcal.identification._data import Observations
from libcal.identification._initial import initial_scanner_pose, mean_centre_in_flange
from libcal.identification._outliers import (
    PoseOutlier,
    median,
    outlier_flags,
    reject_outliers,
    thresholds_note,
)
from libcal.identification._result import CalibrationResult, assemble_result
from libcal.identification._solver import NormalEquations, Solution, levenberg_marquardt
from libcal.identification._sphere_centre import Evaluations, joint_columns
from libcal.identification._weighting import (
    CentreNoise,
    ComponentEstimate,
    centre_covariance,
    estimate_components,
    joint_gram,
)
from libcal.kinematics import forward_kinematics

RobustLoss = Literal["none", "huber"]
Weighting = Literal["estimate", "none"]

#: Re-weighting rounds of the Huber loss (each a full Levenberg–Marquardt solve).
IRLS_ROUNDS = 5


def _huber_weights(rw: FloatArray, threshold: float) -> FloatArray:
    """Per-row Huber weights (3N,) from whitened residuals (3N,), by observation.

    An observation whose residual length exceeds ``threshold`` robust σ (from the median) gets
    weight ``threshold·σ / length``; the rest weight 1.
    """
    per_obs = np.linalg.norm(rw.reshape(-1, 3), axis=1)
    s = 1.4826 * median(per_obs) / np.sqrt(3.0) + 1e-15
    w_obs = np.minimum(1.0, threshold * s * np.sqrt(3.0) / np.maximum(per_obs, 1e-300))
    return np.asarray(np.repeat(w_obs, 3))


#: The refusal when the run's flange orientations are too alike for the closed-form ``T_S_B``.
POSES_TOO_ALIKE = (
    "poses: too little orientation variety — the flange orientations barely differ across the run, "
    "so the scanner pose and the sphere centre on the flange cannot be separated (with one "
    "orientation the scanner position cancels out of eq. 23). Use poses whose flange orientations "
    "differ by tens of degrees about at least two axes."
)


def halves_pairs(n: int) -> np.ndarray:
    """Index pairs ``(⌊n/2⌋, 2)``: observation i with i + ⌊n/2⌋.

    Pairs across the two halves of a run differ in flange orientation even when the run is made
    of equal-posture pairs (which eq. 23 cannot use: the scanner position cancels out).
    """
    m = n // 2
    return np.stack([np.arange(m), np.arange(m) + m], axis=1)


@one_blas_thread
def linear_initial_model(
    prior: CellModel, obs: Observations, *, keep_base: bool = False, keep_sphere: bool = False
) -> CellModel:
    """The start of the iteration: the prior robot, ``T_S_B`` by eq. (21–26), ``c_E`` by eq. (3).

    ``T_S_B`` uses :func:`halves_pairs`, not ``obs.pairs``: the pairs of a run made for the
    reference method have equal orientation, which eq. (23) cannot use. ``keep_base`` /
    ``keep_sphere`` keep the prior's ``T_S_B`` / ``c_E`` (a held group is known, not guessed).
    Returns a :class:`CellModel`.
    """
    T_B_E = forward_kinematics(prior.robot, obs.q)
    T_S_B = (
        prior.T_S_B
        if keep_base
        else initial_scanner_pose(T_B_E, obs.centres_S, halves_pairs(obs.n), refusal=POSES_TOO_ALIKE)[0]
    )
    c_E = prior.c_E if keep_sphere else mean_centre_in_flange(T_S_B @ T_B_E, obs.centres_S)
    return CellModel(prior.robot, T_S_B, c_E)


@one_blas_thread
def calibrate_identified(
    obs: Observations,
    prior: CellModel,
    *,
    initial: Literal["linear", "prior"] = "linear",
    fix: Sequence[str] = (),
    estimate: Sequence[str] | None = None,
    robust: RobustLoss = "none",
    huber_threshold: float = 2.5,
    outlier_rejection: bool = True,
    weighting: Weighting = "estimate",
    noise: CentreNoise | None = None,
    max_iterations: int = 50,
    tolerance: float = 1e-10,
    rank_tol: float = 1e-7,
) -> CalibrationResult:
    """Identify DH errors, ``T_S_B`` and ``c_E`` from sphere centres, iterated to convergence.

    The model ``c_S = T_S_B·exp(D_B)·T_B_E(q; DH)·c_E`` is fitted by Levenberg–Marquardt with column
    scaling over the identifiable parameters only: the identifiable set is found from the
    Jacobian at the initial estimate (:func:`analyse_identifiability`), the rest are held at the
    prior and reported with the reason. Residuals are whitened by ``obs.centre_cov`` when given.

    Parameters
    ----------
    obs : Observations — N poses, joint readings (rad) and centres in {S} (mm).
    prior : CellModel — nominal robot, and a ``T_S_B`` / ``c_E`` guess (used as the start when
        ``initial="prior"``; with ``"linear"`` they come from seed eq. 21–26 instead).
    fix : names of parameters to hold at the prior in addition to the unidentifiable ones. The
        identifiable set is chosen among the others (:func:`choose_parameters`); holding any of
        ``T_S_B``'s or ``c_E``'s names keeps the prior's ``T_S_B`` / ``c_E`` as the start too.
    estimate : if given, estimate only these (every one must be identifiable).
    robust : ``"huber"`` down-weights observations whose whitened residual exceeds
        ``huber_threshold`` robust σ (iteratively re-weighted least squares).
    outlier_rejection : detect gross errors and leave those poses out (default): a redescending
        robust fit, a studentised test with each pose's leverage, a refit on the inliers
        (:mod:`libcal.identification._outliers`, thresholds there and in the message). The
        rejected poses are ``result.outliers``; ``residuals`` still cover every pose. With
        ``False``, ``robust`` applies instead (``"huber"``: bounded, never zero, weight).
    weighting : without ``obs.centre_cov``, ``"estimate"`` (default) weights each pose by
        ``Σ_k = σ_s² I + σ_q² J_q,k J_q,kᵀ`` (scanner noise plus the robot's joint noise through
        the Jacobian, :mod:`libcal.identification._weighting`), the σ not given in ``noise``
        estimated from the residuals by variance-component estimation; ``"none"`` fits with
        equal weights and σ̂² from the residuals. (``robust="huber"`` with the outlier test off
        keeps its own weights, equal but for the Huber factor.)
    noise : the components when known (either may be None: estimated). With both given the
        covariance is known (``noise_known``).
    max_iterations, tolerance : stop when the scaled step is below ``tolerance``.
    rank_tol : threshold of the identifiability analysis (unit-norm columns).

    Raises
    ------
    ValueError
        Too few poses, too little pose variety, unknown names, a requested parameter that the
        poses cannot identify, fewer than half the poses passing the outlier test, or ``noise``
        given with ``centre_cov`` or ``weighting="none"``.
    """
    n = prior.robot.n_joints
    if obs.q.shape[1] != n:
        raise ValueError(f"q: robot {prior.robot.name!r} has {n} joints, observations have {obs.q.shape[1]}")
    if weighting not in ("estimate", "none"):
        raise ValueError(f"weighting: unknown {weighting!r}; choose 'estimate' or 'none'")
    if noise is not None and (obs.centre_cov is not None or weighting == "none"):
        raise ValueError(
            "noise: the components weight the poses, so they cannot go with "
            + (
                "observations' centre_cov (give one or the other)"
                if obs.centre_cov is not None
                else "weighting='none'"
            )
        )
    if obs.n < 6:
        raise ValueError(
            f"observations: {obs.n} poses are too few; at least 6 are needed for T_S_B and c_E "
            "alone, and about 20 or more to identify the DH errors"
        )
    groups = parameter_groups(prior)
    held_groups = {groups.get(nm) for nm in fix}
    model = (
        linear_initial_model(prior, obs, keep_base="base" in held_groups, keep_sphere="sphere" in held_groups)
        if initial == "linear"
        else prior
    )
    chol_inv = None
    if obs.centre_cov is not None:
        chol_inv = np.linalg.inv(np.linalg.cholesky(obs.centre_cov))
    evaluations = Evaluations(obs)
    _, _, J = evaluations.whitened(model, chol_inv)
    choice = choose_parameters(J, prior, fix=fix, estimate=estimate, rank_tol=rank_tol)
    cols = choice.cols
    # Ten spare equations at least: fewer leave no residual to judge the fit or its σ by.
    if 3 * obs.n < len(cols) + 10:
        raise ValueError(
            f"observations: {obs.n} poses give {3 * obs.n} equations for {len(cols)} identifiable "
            f"parameters; use at least {-(-(len(cols) + 10) // 3)} poses (80 or more recommended)"
        )

    sigma_known = obs.centre_cov is not None

    def solve(start: CellModel, weights: FloatArray, tol: float = tolerance) -> Solution:
        def system(m: CellModel) -> NormalEquations:
            _, rw, Jw = evaluations.whitened(m, chol_inv)
            Jc = Jw[:, cols]  # one copy of the free columns
            A = Jc * weights[:, None]
            return NormalEquations(float(rw @ (weights * rw)), A.T @ Jc, A.T @ rw)

        return levenberg_marquardt(start, system, cols, max_iterations=max_iterations, tolerance=tol)

    def whitened(m: CellModel) -> tuple[FloatArray, FloatArray]:
        _, rw, Jw = evaluations.whitened(m, chol_inv)
        return rw, Jw

    weights: FloatArray = np.ones(3 * obs.n)
    iterations = 0
    for _ in range(IRLS_ROUNDS if robust == "huber" and not outlier_rejection else 1):
        if robust == "huber" and not outlier_rejection:
            weights = _huber_weights(whitened(model)[0], huber_threshold)
        sol = solve(model, weights)
        model, iterations = sol.model, iterations + sol.iterations
    inliers = np.ones(obs.n, dtype=bool)
    outliers: tuple[PoseOutlier, ...] = ()
    if outlier_rejection:
        rejection = reject_outliers(sol, solve, whitened, cols)
        sol, inliers, iterations = rejection.solution, rejection.inliers, iterations + rejection.iterations
        residual_lengths = np.linalg.norm(obs.centres_S - sol.model.predict_centres(obs.q), axis=1)
        outliers = outlier_flags(rejection.statistics, residual_lengths, inliers)
        n_in = int(inliers.sum())
        if 3 * n_in < len(cols) + 10 or 2 * n_in < obs.n:
            raise ValueError(
                f"observations: only {n_in} of {obs.n} poses pass the outlier test, too few to "
                f"calibrate {len(cols)} parameters on (a majority of gross errors is beyond what the "
                "test can tell from good data) — check the scans, the joint readings' order and the "
                "robot model, or switch the test off"
            )
    dof = max(3 * int(inliers.sum()) - len(cols), 1)
    noise_used: CentreNoise | None = None
    vce: ComponentEstimate | None = None
    noise_note = ""
    huber_only = robust == "huber" and not outlier_rejection  # its weights are the robust ones
    weigh = (
        not sigma_known and not huber_only and weighting == "estimate" and sol.equations.cost > 1e-20 * dof
    )
    if weigh and noise is not None and noise.known:
        noise_used = noise
    elif weigh:
        s2_start = sol.equations.cost / dof
        given = noise or CentreNoise()
        s2_s = s2_start / 2 if given.scanner_sigma is None else given.scanner_sigma**2
        s2_q = None if given.joint_sigma is None else given.joint_sigma**2
        r_all, J_all = evaluations.raw(sol.model)
        G = joint_gram(joint_columns(sol.model, J_all))
        if s2_q is None:
            s2_q = s2_start / 2 / float(np.mean(np.trace(G, axis1=1, axis2=2)) / 3)
        vce = estimate_components(
            r_all[inliers],
            J_all[inliers][:, :, cols],
            G[inliers],
            s2_s,
            s2_q,
            scanner_free=given.scanner_sigma is None,
            joint_free=given.joint_sigma is None,
        )
        noise_used = CentreNoise(float(np.sqrt(vce.s2_scanner)), float(np.sqrt(vce.s2_joint)))
    if noise_used is not None:
        sigma_s, sigma_q = float(noise_used.scanner_sigma or 0.0), float(noise_used.joint_sigma or 0.0)
        G = joint_gram(joint_columns(sol.model, evaluations.raw(sol.model)[1]))
        cov = centre_covariance(G, sigma_s**2, sigma_q**2)
        chol_inv = np.linalg.inv(np.linalg.cholesky(cov))
        sol = solve(sol.model, np.repeat(inliers, 3).astype(float))
        iterations += sol.iterations
        how = "given" if noise is not None and noise.known else "estimated from the residuals (VCE)"
        noise_note = (
            f"; weighted by Σ_k = σ_s² I + σ_q² J_q J_qᵀ, {how}: σ_s {sigma_s:.4f} mm, "
            f"σ_q {1e6 * sigma_q:.2f} µrad" + ("" if vce is None else f" ({vce.note})")
        )
    whitened_fit = sigma_known or noise_used is not None
    s2 = 1.0 if whitened_fit else sol.equations.cost / dof
    residuals, J_mm = evaluations.raw(sol.model)
    result = assemble_result(
        "identified",
        prior,
        choice,
        sol,
        residuals,
        s2,
        dof,
        iterations,
        inliers=inliers,
        noise_known=whitened_fit,
        J_mm=J_mm,
    )
    result = replace(result, noise=noise_used, noise_estimate=vce, message=result.message + noise_note)
    if not outlier_rejection:
        return replace(result, message=f"{result.message}; outlier rejection off")
    note = f"{len(outliers)} of {obs.n} poses rejected as gross errors ({thresholds_note()})"
    return replace(result, outliers=outliers, message=f"{result.message}; {note}")
