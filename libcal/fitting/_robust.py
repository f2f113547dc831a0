"""Robust sphere estimation: RANSAC on minimal samples, then a median/MAD-trimmed geometric refit.

Minimal samples: with the radius known, 3 points and ``R`` give the two centres on either side of
the plane through them (both are scored); with the radius free, 4 points give one sphere. Samples
are drawn in vectorised batches from the injected generator and scored on a random subset of the
cloud; the number of batches adapts to the best inlier ratio seen (Fischler & Bolles 1981).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray
from libcal.fitting._geometric import _Solution, solve_lm

#: Hypotheses drawn per vectorised batch, and the size of the subset they are scored on.
_BATCH = 32
_SCORE_SUBSET = 2000
#: MAD of a normal distribution is 0.6745σ.
MAD_TO_SIGMA = 1.4826


def _centres_fixed(samples: FloatArray, radius: float) -> FloatArray:
    """Centres ``(2K, 3)`` of the spheres of ``radius`` through point triples ``(K, 3, 3)``.

    Triples that are (nearly) collinear or whose circumcircle is wider than the sphere give NaN.
    """
    a, b, c = samples[:, 0], samples[:, 1], samples[:, 2]
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    n2 = np.einsum("ij,ij->i", n, n)
    ok = n2 > 1e-12 * np.einsum("ij,ij->i", ab, ab) * np.einsum("ij,ij->i", ac, ac)
    n2 = np.where(ok, n2, 1.0)
    circ = a + (
        np.einsum("i,ij->ij", np.einsum("ij,ij->i", ac, ac), np.cross(n, ab))
        + np.einsum("i,ij->ij", np.einsum("ij,ij->i", ab, ab), np.cross(ac, n))
    ) / (2.0 * n2[:, None])
    h2 = radius**2 - np.einsum("ij,ij->i", circ - a, circ - a)
    ok &= h2 >= 0.0
    offset = (np.sqrt(np.where(ok, h2, 0.0)) / np.sqrt(n2))[:, None] * n
    centres = np.concatenate([circ + offset, circ - offset])
    centres[~np.concatenate([ok, ok])] = np.nan
    return centres


def _spheres_free(samples: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centres ``(K, 3)`` and radii ``(K,)`` of the spheres through point quadruples ``(K, 4, 3)``.

    Quadruples that are (nearly) coplanar give NaN.
    """
    p0 = samples[:, 0]
    D = samples[:, 1:] - p0[:, None]
    rhs = 0.5 * np.einsum("kij,kij->ki", D, D)
    det = np.linalg.det(D)
    scale = np.prod(np.linalg.norm(D, axis=2), axis=1)
    ok = np.abs(det) > 1e-9 * scale
    D[~ok] = np.eye(3)
    offsets = np.linalg.solve(D, rhs[..., None])[..., 0]
    centres = p0 + offsets
    radii = np.linalg.norm(offsets, axis=1)
    centres[~ok] = np.nan
    radii[~ok] = np.nan
    return centres, radii


@dataclass(frozen=True)
class RansacHypothesis:
    """The best minimal-sample sphere: centre (3,) mm, radius mm, hypotheses scored."""

    centre: FloatArray
    radius: float
    hypotheses: int
    subset_inlier_ratio: float


def ransac_sphere(
    p: FloatArray,
    rng: np.random.Generator,
    radius: float,
    *,
    fix_radius: bool,
    threshold: float,
    confidence: float,
    max_hypotheses: int,
) -> RansacHypothesis | None:
    """Best minimal-sample sphere of the trusted cloud ``p`` ``(N, 3)``; None if none is valid."""
    m = 3 if fix_radius else 4
    subset = p if len(p) <= _SCORE_SUBSET else p[rng.choice(len(p), _SCORE_SUBSET, replace=False)]
    best: RansacHypothesis | None = None
    best_count = 0
    needed = float(max_hypotheses)
    drawn = 0
    while drawn < min(needed, max_hypotheses):
        batch = min(_BATCH, max_hypotheses - drawn)
        idx = rng.integers(0, len(p), size=(batch, m))
        if fix_radius:
            centres = _centres_fixed(p[idx], radius)
            radii = np.full(len(centres), radius)
        else:
            centres, radii = _spheres_free(p[idx])
        drawn += batch
        valid = np.isfinite(radii) & np.all(np.isfinite(centres), axis=1)
        if not np.any(valid):
            continue
        centres, radii = centres[valid], radii[valid]
        diff = subset[None, :, :] - centres[:, None, :]
        d2 = np.einsum("hij,hij->hi", diff, diff)
        lo = np.maximum(radii - threshold, 0.0) ** 2
        hi = (radii + threshold) ** 2
        counts = np.count_nonzero((d2 >= lo[:, None]) & (d2 <= hi[:, None]), axis=1)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best_count = int(counts[k])
            w = best_count / len(subset)
            best = RansacHypothesis(centres[k], float(radii[k]), drawn, w)
            p_good = w**m
            needed = float(drawn) if p_good >= 1.0 else np.log(1.0 - confidence) / np.log1p(-p_good)
    if best is None:
        return None
    return RansacHypothesis(best.centre, best.radius, drawn, best.subset_inlier_ratio)


@dataclass(frozen=True)
class TrimmedFit:
    """A geometric fit on the points kept by the median/MAD trim, with the trim's bookkeeping."""

    solution: _Solution
    inliers: np.ndarray
    iterations: int
    rounds: int
    stable: bool


def trimmed_refit(
    p: FloatArray,
    centre: FloatArray,
    radius: float,
    inliers: np.ndarray,
    *,
    fix_radius: bool,
    trim: float,
    max_rounds: int,
) -> TrimmedFit:
    """Alternate a geometric fit on ``inliers`` with re-selecting ``|r − med| ≤ trim·1.4826·MAD``.

    The median and MAD are those of the current inliers' residuals; the cut never falls below
    1 nm, so exact data keeps all its points. Stops when the inlier set no longer changes.
    """
    sol = solve_lm(p[inliers], centre, radius, fix_radius=fix_radius)
    iterations = sol.iterations
    for rounds in range(1, max_rounds + 1):
        d = p - sol.centre
        r = np.sqrt(np.einsum("ij,ij->i", d, d)) - sol.radius
        r_in = r[inliers]
        med = float(np.median(r_in))
        mad = float(np.median(np.abs(r_in - med)))
        new = np.abs(r - med) <= max(trim * MAD_TO_SIGMA * mad, 1e-6)
        if np.array_equal(new, inliers):
            return TrimmedFit(sol, inliers, iterations, rounds, True)
        if np.count_nonzero(new) < 4:
            return TrimmedFit(sol, inliers, iterations, rounds, False)
        inliers = new
        sol = solve_lm(p[inliers], sol.centre, sol.radius, fix_radius=fix_radius)
        iterations += sol.iterations
    return TrimmedFit(sol, inliers, iterations, max_rounds, False)
