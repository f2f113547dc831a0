"""The robust sphere fit of one scan: RANSAC → trimmed geometric refit → size check → verdict.

A cloud of more than :data:`SAMPLE_SIZE` points (or any cloud with a noise model) is fitted in two
stages: RANSAC and the trimmed refit on an evenly strided sample of about :data:`SAMPLE_SIZE`
points, then the trimmed (weighted) Gauss–Newton passes of :mod:`libcal.fitting._full` over every
point, which cost about one pass over the cloud per step (issue 20: ≥ 10 M points/s end to end).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from libcal._threads import one_blas_thread
from libcal._validation import FloatArray
from libcal.fitting._cloud import check_cloud
from libcal.fitting._full import FullFit, full_fit
from libcal.fitting._geometric import covariance, solve_lm
from libcal.fitting._noise import ScannerNoise
from libcal.fitting._quality import SphereAcceptance, SphereFit, cap_half_angle
from libcal.fitting._robust import MAD_TO_SIGMA, TrimmedFit, ransac_sphere, trimmed_refit

#: Clouds above this many points are first fitted on an evenly strided sample of about this size.
SAMPLE_SIZE = 10_000
#: Points the cap half-angle's quantile is taken over (an evenly strided subset of the inliers).
_CAP_SAMPLE = 50_000


@one_blas_thread
def fit_sphere(
    points: Any,
    rng: np.random.Generator,
    *,
    radius: float = 30.0,
    fix_radius: bool = True,
    acceptance: SphereAcceptance | None = None,
    inlier_threshold: float = 0.5,
    trim: float = 3.0,
    confidence: float = 0.999,
    max_hypotheses: int = 2000,
    max_trim_rounds: int = 10,
    noise: ScannerNoise | None = None,
) -> SphereFit:
    """Fit a sphere to a scan robustly and judge whether the scan is fit for calibration.

    1. RANSAC: minimal samples (3 points and the known radius, or 4 points with the radius free)
       drawn from ``rng``, scored by the points within ``inlier_threshold`` of the surface.
    2. Trimmed refit: geometric Levenberg–Marquardt on ``|p − c| − R`` over the inliers,
       re-selecting ``|r − median| ≤ trim·1.4826·MAD`` until the set is stable.
    3. Check: a free-radius fit on the final inliers gives the diameter compared with nominal.
    4. Verdict: the quality figures against ``acceptance``.

    Above :data:`SAMPLE_SIZE` points, steps 1–2 run on an evenly strided sample and the trimmed
    refit is then carried to every point by Gauss–Newton passes (:mod:`libcal.fitting._full`;
    the trim's median and MAD over a strided subset of the inliers' residuals), step 3 likewise.

    With ``noise`` (the scanner's noise model, the points in its frame {S}), steps 2–3 are
    weighted: each residual by ``1/σ²(p)`` of :class:`ScannerNoise` at the sample fit's centre,
    and the trim is on the residuals divided by their σ. With noise along the ray several times
    the lateral noise this reaches the Cramér–Rao bound, where the unweighted fit stays above it
    (``bench/sphere_fit.py``, the anisotropic rows).

    Parameters
    ----------
    points : (N, 3) mm, N ≥ 4, a scan of the criterion sphere (any frame; for scans {S}).
    rng : the generator that draws the RANSAC samples (the only randomness).
    radius : mm, the criterion sphere's nominal radius (60 mm diameter → 30).
    fix_radius : fit the centre with the radius held at ``radius`` (the default; the diameter is
        known) or fit the radius too.
    acceptance : thresholds of the verdict; ``SphereAcceptance()`` when None.
    inlier_threshold : mm, RANSAC's distance to the surface that counts a point as an inlier.
    trim : MAD multiple of the trimmed refit (3 keeps 99.7 % of Gaussian noise).
    confidence : RANSAC's probability of drawing at least one all-inlier sample.
    max_hypotheses : upper bound on minimal samples drawn.
    max_trim_rounds : upper bound on trim/refit rounds.
    noise : the scanner's noise model, or None (equal weights, the default).

    Returns
    -------
    SphereFit
        Centre (3,) mm and its covariance (3, 3) mm², radius, inlier mask and the quality figures,
        with ``accepted`` and, if rejected, the ``reason``.

    Raises
    ------
    ValueError
        If ``points`` is not a finite ``(N, 3)`` array with N ≥ 4, or its points coincide, are
        collinear or coplanar; if a parameter is out of range; or if no minimal sample yields a
        sphere (e.g. a flat patch wider than the sphere). A calibration records the message as the
        scan's rejection reason and goes on without it.
    """
    p = check_cloud(points)
    if not np.isfinite(radius) or radius <= 0:
        raise ValueError(f"radius: expected a positive length in mm, got {radius}")
    if inlier_threshold <= 0 or trim <= 0:
        raise ValueError("inlier_threshold, trim: must be positive")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a probability in (0, 1), got {confidence}")
    rule = SphereAcceptance() if acceptance is None else acceptance

    hyp = ransac_sphere(
        p,
        rng,
        radius,
        fix_radius=fix_radius,
        threshold=inlier_threshold,
        confidence=confidence,
        max_hypotheses=max_hypotheses,
    )
    if hyp is None:
        raise ValueError(
            f"points: no sphere{f' of radius {radius} mm' if fix_radius else ''} passes through "
            f"any of the {max_hypotheses} minimal samples"
        )
    stride = 1 if len(p) <= SAMPLE_SIZE else len(p) // SAMPLE_SIZE
    sample = p if stride == 1 else p[::stride]
    d = sample - hyp.centre
    start = np.abs(np.sqrt(np.einsum("ij,ij->i", d, d)) - hyp.radius) <= inlier_threshold
    if np.count_nonzero(start) < 4:
        raise ValueError("points: fewer than 4 points lie near the best RANSAC sphere")
    fit = trimmed_refit(
        sample,
        hyp.centre,
        hyp.radius,
        start,
        fix_radius=fix_radius,
        trim=trim,
        max_rounds=max_trim_rounds,
    )
    if sample is p and noise is None:
        sol, inliers = fit.solution, fit.inliers
        cov, radius_std, _ = covariance(sol, fix_radius)
        on = p[inliers]
        iterations = fit.iterations
        trim_rounds, stable = fit.rounds, fit.stable
        if fix_radius:
            check = solve_lm(on, sol.centre, sol.radius, fix_radius=False)
            free_radius = check.radius
            iterations += check.iterations
        else:
            free_radius = sol.radius
        centre, fitted_radius, converged = sol.centre, sol.radius, sol.converged
        form = float(np.sqrt(np.mean(sol.residuals**2)))
        lm_message = sol.message
    else:
        weights = None if noise is None else _weights(noise, p, fit.solution.centre)
        full = full_fit(
            p,
            fit.solution.centre,
            fit.solution.radius,
            _trim_rule(sample, fit, trim, None if weights is None else weights[::stride]),
            weights=weights,
            fix_radius=fix_radius,
            trim=trim,
            max_rounds=max_trim_rounds,
        )
        inliers, centre, fitted_radius, free_radius = full.inliers, full.centre, full.radius, full.free_radius
        cov, radius_std = _full_covariance(full, fix_radius)
        on = p[np.flatnonzero(inliers)[:: max(1, int(np.count_nonzero(inliers)) // _CAP_SAMPLE)]]
        iterations, trim_rounds, stable = fit.iterations + full.passes, fit.rounds, full.stable
        converged, form = full.converged, full.form_rms
        lm_message = (
            f"{full.passes} full-cloud passes"
            f"{'' if weights is None else ' (weighted by the noise model)'}"
            f", {'step below tolerance' if full.converged else 'not converged'}"
        )

    n_inliers = int(np.count_nonzero(inliers))
    cap = cap_half_angle(on, centre)
    ratio = n_inliers / len(p)
    deviation = 2.0 * (free_radius - radius)
    reasons = rule.reasons(
        n_inliers=n_inliers,
        cap_half_angle=cap,
        inlier_ratio=ratio,
        diameter_deviation=deviation,
        form_error_rms=form,
    )
    return SphereFit(
        centre=np.array(centre, dtype=np.float64),
        radius=float(fitted_radius),
        radius_fixed=fix_radius,
        centre_cov=cov.copy(),
        radius_std=radius_std,
        free_radius=free_radius,
        n_points=len(p),
        n_inliers=n_inliers,
        inlier_ratio=ratio,
        inliers=inliers.copy(),
        cap_half_angle=cap,
        form_error_rms=form,
        diameter_deviation=deviation,
        accepted=not reasons,
        reason="; ".join(reasons),
        iterations=iterations,
        converged=converged and stable,
        message=(
            f"RANSAC: {hyp.hypotheses} hypotheses, subset inlier ratio "
            f"{hyp.subset_inlier_ratio:.3f}; trim: {trim_rounds} rounds"
            f"{'' if stable else ' (inlier set not stable)'}; LM: {lm_message}"
        ),
    )


def _weights(noise: ScannerNoise, p: FloatArray, centre: FloatArray) -> FloatArray:
    """``1/σ²`` (N,) of each point's residual at ``centre``, scaled to mean 1."""
    w = 1.0 / np.maximum(noise.residual_variance(p, centre), 1e-300)
    return np.asarray(w / w.mean())


def _trim_rule(
    sample: FloatArray, fit: TrimmedFit, trim: float, weights: FloatArray | None
) -> tuple[float, float]:
    """(median, cut) of the sample's final trim on its (normalised) residuals."""
    sol = fit.solution
    d = sample - sol.centre
    r = np.sqrt(np.einsum("ij,ij->i", d, d)) - sol.radius
    z = (r if weights is None else r * np.sqrt(weights))[fit.inliers]
    med = float(np.median(z))
    return med, max(trim * MAD_TO_SIGMA * float(np.median(np.abs(z - med))), 1e-6)


def _full_covariance(full: FullFit, fix_radius: bool) -> tuple[FloatArray, float]:
    """``σ̂²(JᵀWJ)⁻¹``: the centre's (3, 3) mm² and the radius σ mm (0 if fixed)."""
    cov = full.s2 * np.linalg.pinv(full.JtJ)
    return np.asarray(cov[:3, :3], dtype=np.float64), 0.0 if fix_radius else float(np.sqrt(cov[3, 3]))
