"""The full-cloud stage of a sphere fit: trimmed Gauss–Newton passes built from ``|p|²`` and ``p·c``.

A large cloud is first fitted on a strided sample (RANSAC, trimmed refit); this stage carries that
fit to every point. One pass per step: the distances ``|p − c| = √(|p|² − 2p·c + |c|²)`` need one
matrix–vector product with the precomputed ``|p|²`` (no ``(N, 3)`` temporary), the trim selects the
inliers, and the gradient of the (weighted) least-squares cost comes from two more products,
``Σ a p`` and ``Σ (a/|p − c|) p`` with ``a`` the inlier weights:

``Σ a u r = (Σ a p − c Σ a) − R (Σ (a/d) p − c Σ a/d)``, ``u = (p − c)/d``, ``r = d − R``.

The Gauss–Newton matrix ``Σ a u uᵀ`` (with ``Σ a u`` and ``Σ a`` when the radius is free) is
computed exactly in the first pass and whenever a step is large; from within a few µm of the
optimum a fixed matrix changes the convergence rate, not the optimum, which is where the
gradient vanishes. The trim is that of :func:`~libcal.fitting._robust.trimmed_refit` on the
(normalised, when weighted) residuals, its median and MAD taken over an evenly strided subset of
about :data:`STATS_SAMPLE` inlier residuals.

Rounding: ``|p|² − 2p·c + |c|²`` loses the digits of ``|p|²`` — about 1e-11 mm² for a cloud 250 mm
from the origin, 1e-13 mm in the distance, far below the 1e-7 mm step tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray
from libcal.fitting._robust import MAD_TO_SIGMA

#: Residuals behind the trim's median and MAD (an evenly strided subset of the inliers).
STATS_SAMPLE = 50_000
#: Re-selections of the trim on the strided subset within one pass.
SUBSET_ROUNDS = 10
#: mm; the size check's free-radius fit stops at steps below this (its verdict is on 0.1 mm).
CHECK_TOLERANCE = 1e-6
#: mm; a step longer than this re-evaluates the exact Gauss–Newton matrix in the next pass.
_FRESH_MATRIX_STEP = 1e-3


@dataclass(frozen=True, eq=False)
class FullFit:
    """The full-cloud fit.

    Attributes
    ----------
    centre : (3,) mm; radius : mm.
    JtJ : (k, k), ``Σ a JᵢᵀJᵢ`` over the inliers (k = 3, or 4 with the radius free), from the last
        exact evaluation (within a few µm of the optimum).
    inliers : (N,) bool; s2 : σ̂², ``Σ a r² / (n_in − k)`` (mm² per unit weight).
    form_rms : mm, RMS of ``|p − c| − R`` over the inliers (unweighted).
    free_radius : mm, the free-radius optimum on the same inliers and weights (``radius`` when free).
    passes : passes over the cloud; stable : the inlier set no longer changed; converged : the
        step fell below the tolerance.
    """

    centre: FloatArray
    radius: float
    JtJ: FloatArray
    inliers: np.ndarray
    s2: float
    form_rms: float
    free_radius: float
    passes: int
    stable: bool
    converged: bool


class _Cloud:
    """A trusted cloud ``(N, 3)`` mm with ``|p|²`` and the per-point weights (None: all 1)."""

    def __init__(self, p: FloatArray, weights: FloatArray | None) -> None:
        self.p = p
        self.pp = np.einsum("ij,ij->i", p, p)
        self.weights = weights
        self.root_w = None if weights is None else np.sqrt(weights)
        self.stride = max(1, len(p) // STATS_SAMPLE)

    def distances(self, c: FloatArray) -> FloatArray:
        """``|p − c|`` (N,) mm."""
        d2 = self.p @ (-2.0 * c)
        d2 += self.pp
        d2 += float(c @ c)
        np.maximum(d2, 0.0, out=d2)
        return np.sqrt(d2, out=d2)

    def select(
        self, r: FloatArray, base: np.ndarray | None, rule: tuple[float, float], trim: float
    ) -> np.ndarray:
        """Inliers ``|z − med| ≤ cut`` of the (normalised) residuals ``z`` at one set of parameters.

        ``(med, cut)`` come from the strided subset of ``z`` over the ``base`` inliers (over the
        points within ``rule`` = (median, cut) when ``base`` is None), re-selected on that subset
        until it is stable (at most :data:`SUBSET_ROUNDS` times), then applied to every point.
        """
        z = r if self.root_w is None else r * self.root_w
        sub = z[:: self.stride]
        keep = np.abs(sub - rule[0]) <= rule[1] if base is None else base[:: self.stride]
        med, cut = rule
        for _ in range(SUBSET_ROUNDS):
            kept = sub[keep]
            med = float(np.median(kept))
            cut = max(trim * MAD_TO_SIGMA * float(np.median(np.abs(kept - med))), 1e-6)
            again = np.abs(sub - med) <= cut
            if np.array_equal(again, keep):
                break
            keep = again
        dev = z - med
        np.abs(dev, out=dev)
        return np.asarray(dev <= cut)

    def inlier_weights(self, mask: np.ndarray) -> FloatArray:
        return mask.astype(np.float64) if self.weights is None else np.where(mask, self.weights, 0.0)

    def gauss_newton_matrix(self, c: FloatArray, dist: FloatArray, a: FloatArray) -> FloatArray:
        """``Σ a u uᵀ`` (3, 3) from ``Σ (a/d²) p pᵀ`` and its first moments (one ``(N, 3)`` pass)."""
        v = a / (dist * dist)
        m1 = self.p.T @ v
        m2 = (self.p * v[:, None]).T @ self.p
        return np.asarray(m2 - np.outer(c, m1) - np.outer(m1, c) + float(v.sum()) * np.outer(c, c))

    def gradient_terms(
        self, c: FloatArray, radius: float, dist: FloatArray, a: FloatArray
    ) -> tuple[FloatArray, FloatArray, float, float]:
        """``(Σ a u r, Σ a u, Σ a r, Σ a)`` at ``(c, radius)`` over weights ``a``."""
        inv = a / dist
        s_a, s_inv = float(a.sum()), float(inv.sum())
        sum_u = self.p.T @ inv - c * s_inv
        sum_ur = (self.p.T @ a - c * s_a) - radius * sum_u
        sum_r = float(a @ dist) - radius * s_a
        return sum_ur, sum_u, sum_r, s_a


def _normal(uu: FloatArray, sum_u: FloatArray, s_a: float, k: int) -> FloatArray:
    if k == 3:
        return uu
    H = np.empty((4, 4))
    H[:3, :3] = uu
    H[:3, 3] = H[3, :3] = sum_u
    H[3, 3] = s_a
    return H


def _gradient(sum_ur: FloatArray, sum_r: float, k: int) -> FloatArray:
    """``Jᵀ W r`` with ``J = [−u, −1]``: ``(−Σ a u r, −Σ a r)``."""
    return -sum_ur if k == 3 else np.append(-sum_ur, -sum_r)


def full_fit(
    p: FloatArray,
    centre: FloatArray,
    radius: float,
    rule: tuple[float, float],
    *,
    weights: FloatArray | None,
    fix_radius: bool,
    trim: float,
    max_rounds: int,
    tolerance: float = 1e-7,
    max_iterations: int = 50,
) -> FullFit:
    """Carry a sample's fit ``(centre, radius)`` and trim ``rule`` (median, cut) to the cloud ``p``.

    Each pass re-selects the inliers at the current parameters and takes one Gauss–Newton step;
    it stops when the inlier set is unchanged and the step is below ``tolerance`` mm (the
    parameters returned are those of that pass), after ``max_rounds`` changes of the set, or
    after ``max_iterations`` passes. ``weights`` (N,), mean about 1, are the inverse variances of
    the residuals (None: equal). Then, with the radius fixed, the free-radius optimum on the same
    inliers (the size check) by the same passes, started from the fixed-radius solution.
    """
    cloud = _Cloud(p, weights)
    k = 3 if fix_radius else 4
    x = np.append(np.asarray(centre, dtype=np.float64), radius)
    mask: np.ndarray | None = None
    uu: FloatArray = np.zeros((3, 3))
    fresh = True
    changes, passes, stable, converged = 0, 0, False, False
    while passes < max_iterations:
        passes += 1
        dist = cloud.distances(x[:3])
        r = dist - x[3]
        new = cloud.select(r, mask, rule, trim)
        stable = mask is not None and bool(np.array_equal(new, mask))
        if mask is not None and not stable:
            changes += 1
        mask = new
        a = cloud.inlier_weights(mask)
        if fresh:
            uu = cloud.gauss_newton_matrix(x[:3], dist, a)
        sum_ur, sum_u, sum_r, s_a = cloud.gradient_terms(x[:3], x[3], dist, a)
        H = _normal(uu, sum_u, s_a, k)
        step = np.linalg.solve(H, -_gradient(sum_ur, sum_r, k))
        size = float(np.linalg.norm(step))
        if size < tolerance and stable:
            converged = True
            break
        if changes >= max_rounds and size < tolerance:
            break
        fresh = size > _FRESH_MATRIX_STEP
        x[:k] += step
    assert mask is not None
    n_in = int(np.count_nonzero(mask))
    wr = a * r
    s2 = float(wr @ r) / max(n_in - k, 1)
    r_in = r[mask]
    form = float(np.sqrt(np.mean(r_in * r_in)))
    free = float(x[3])
    if fix_radius:
        free = _free_radius(
            cloud, x.copy(), uu, a, (sum_ur, sum_u, sum_r, s_a), CHECK_TOLERANCE, max_iterations
        )
    return FullFit(
        centre=x[:3].copy(),
        radius=float(x[3]),
        JtJ=H,
        inliers=mask,
        s2=s2,
        form_rms=form,
        free_radius=free,
        passes=passes,
        stable=stable,
        converged=converged,
    )


def _free_radius(
    cloud: _Cloud,
    x: FloatArray,
    uu: FloatArray,
    a: FloatArray,
    terms: tuple[FloatArray, FloatArray, float, float],
    tolerance: float,
    max_iterations: int,
) -> float:
    """The free-radius optimum's radius from ``x`` on fixed weights ``a``; ``terms`` are at ``x``."""
    for _ in range(max_iterations):
        sum_ur, sum_u, sum_r, s_a = terms
        step = np.linalg.solve(_normal(uu, sum_u, s_a, 4), -_gradient(sum_ur, sum_r, 4))
        x += step
        if float(np.linalg.norm(step)) < tolerance:
            break
        dist = cloud.distances(x[:3])
        if float(np.linalg.norm(step)) > _FRESH_MATRIX_STEP:
            uu = cloud.gauss_newton_matrix(x[:3], dist, a)
        terms = cloud.gradient_terms(x[:3], x[3], dist, a)
    return float(x[3])
