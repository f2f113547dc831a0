"""The full-cloud stage of a sphere fit: trimmed Gauss–Newton passes built from ``|p|²`` and ``p·c``.

A large cloud is first fitted on a strided sample (RANSAC, trimmed refit); this stage carries that
fit to every point. One pass per step: the distances ``|p − c| = √(|p|² − 2p·c + |c|²)`` need one
matrix–vector product with the precomputed ``|p|²`` (no ``(N, 3)`` temporary), the trim selects the
inliers, and the gradient of the (weighted) least-squares cost comes from two more products,
``Σ a p`` and ``Σ (a/|p − c|) p`` with ``a`` the inlier weights:

``Σ a u r = (Σ a p − c Σ a) − R (Σ (a/d) p − c Σ a/d)``, ``u = (p − c)/d``, ``r = d − R``.

and the Gauss–Newton matrix ``Σ a u uᵀ`` (with ``Σ a u`` and ``Σ a`` when the radius is free)
from ``Σ (a/d²) p pᵀ`` and its first moments. The trim is that of
:func:`~libcal.fitting._robust.trimmed_refit` on the (normalised, when weighted) residuals, its
median and MAD taken over an evenly strided subset of about :data:`STATS_SAMPLE` of them.

Between passes the trim's re-selection runs on the Gauss–Newton model of the pass: only points
within :data:`BAND` of the cut can change sides while the parameters and the cut move by less
than that, so those are re-evaluated exactly and their entry or exit corrects the model's
gradient and matrix; the next pass then checks the result on every point (the inlier set
unchanged, the step below the tolerance). From a sample's fit two passes usually suffice; the
model is exact to second order in the step (µm² / R, far below the tolerance).

Rounding: ``|p|² − 2p·c + |c|²`` loses the digits of ``|p|²`` — about 1e-11 mm² for a cloud 250 mm
from the origin, 1e-13 mm in the distance, far below the 1e-7 mm step tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray
from libcal.fitting._robust import MAD_TO_SIGMA

#: Residuals behind the trim's median and MAD (an evenly strided subset of the inliers).
STATS_SAMPLE = 20_000
#: Re-selections of the trim on the strided subset at one set of parameters.
SUBSET_ROUNDS = 10
#: mm (of normalised residual); the points this close to the cut are re-selected between passes.
BAND = 2e-3
#: mm; the size check's free-radius fit stops when its next step would be below this (its
#: verdict is on 0.1 mm): a Gauss–Newton step ``δ`` is exact up to about ``|δ|²/R``.
CHECK_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class FullFit:
    """The full-cloud fit.

    Attributes
    ----------
    centre : (3,) mm; radius : mm.
    JtJ : (k, k), ``Σ a JᵢᵀJᵢ`` over the inliers at the solution (k = 3, or 4 with the radius free).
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


#: The index pairs (j ≤ k) of the second moments, in the order of the rows of ``_Cloud.M``.
_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


class _Cloud:
    """A trusted cloud ``(N, 3)`` mm with ``|p|²`` and the per-point weights (None: all 1)."""

    def __init__(self, p: FloatArray, weights: FloatArray | None) -> None:
        self.p = p
        # The monomials as contiguous N-long rows (10, N): 1, x, y, z, xx, xy, xz, yy, yz, zz.
        # Every sum a pass needs is then one BLAS matrix–vector product with them, at memory
        # speed (NumPy's kernels on the 3-wide rows of (N, 3) are several times slower).
        M = np.empty((10, len(p)))
        M[0] = 1.0
        M[1:4] = p.T
        for row, (j, k) in enumerate(_PAIRS, start=4):
            np.multiply(M[1 + j], M[1 + k], out=M[row])
        self.M = M
        self.P = M[1:4]
        self.pp = M[4] + M[7] + M[9]
        self.weights = weights
        self.root_w = None if weights is None else np.sqrt(weights)
        self.max_root_w = 1.0 if self.root_w is None else float(self.root_w.max())
        self.stride = max(1, len(p) // STATS_SAMPLE)
        self.subset = p[:: self.stride]
        self.subset_root_w = None if self.root_w is None else self.root_w[:: self.stride]

    def distances(self, c: FloatArray) -> FloatArray:
        """``|p − c|`` (N,) mm."""
        d2 = (-2.0 * c) @ self.P
        d2 += self.pp
        d2 += float(c @ c)
        np.maximum(d2, 0.0, out=d2)
        return np.sqrt(d2, out=d2)

    def normalised(self, r: FloatArray, idx: slice | np.ndarray = slice(None)) -> FloatArray:
        """``z = r·√w`` of the points ``idx`` (``r`` already restricted to them)."""
        return r if self.root_w is None else r * self.root_w[idx]

    def weights_of(self, mask: np.ndarray, idx: slice | np.ndarray = slice(None)) -> FloatArray:
        """Per-point weights ``a`` of the points ``idx``: ``w`` where ``mask``, else 0."""
        if self.weights is None:
            return mask.astype(np.float64)
        return np.where(mask, self.weights[idx], 0.0)

    def subset_rule(self, x: FloatArray, keep: np.ndarray, trim: float) -> tuple[float, float, np.ndarray]:
        """(median, cut, kept) of the trim on the strided subset at parameters ``x``."""
        d = self.subset - x[:3]
        z = np.sqrt(np.einsum("ij,ij->i", d, d)) - x[3]
        if self.subset_root_w is not None:
            z *= self.subset_root_w
        return _rule_fixed_point(z, keep, trim)


def _rule_fixed_point(z: FloatArray, keep: np.ndarray, trim: float) -> tuple[float, float, np.ndarray]:
    """Re-select ``|z − med| ≤ trim·1.4826·MAD`` over ``keep`` until stable (≤ SUBSET_ROUNDS)."""
    med, cut = 0.0, 0.0
    for _ in range(SUBSET_ROUNDS):
        kept = z[keep]
        med = float(np.median(kept))
        cut = max(trim * MAD_TO_SIGMA * float(np.median(np.abs(kept - med))), 1e-6)
        again = np.abs(z - med) <= cut
        if np.array_equal(again, keep):
            break
        keep = again
    return med, cut, keep


@dataclass(frozen=True, eq=False)
class _Pass:
    """One pass over the cloud at ``x``: the inliers, their trim and the normal equations."""

    x: FloatArray
    mask: np.ndarray
    z: FloatArray
    r: FloatArray
    a: FloatArray
    med: float
    cut: float
    H4: FloatArray
    g4: FloatArray


def _equations(
    cloud: _Cloud, x: FloatArray, dist: FloatArray, a: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """``JᵀWJ`` (4, 4) and ``JᵀWr`` (4,), ``J = [−u, −1]``, at ``x`` with distances ``dist`` and
    per-point weights ``a`` (0 outside the inliers), from matrix–vector products with ``p``."""
    c, radius, M = x[:3], float(x[3]), cloud.M
    inv = a / dist
    mv = M @ (inv / dist)  # Σ v·(1, p, p pᵀ) with v = a/d²
    m_inv, m_a = M[:4] @ inv, M[:4] @ a
    m2 = np.empty((3, 3))
    for row, (j, k) in enumerate(_PAIRS, start=4):
        m2[j, k] = m2[k, j] = mv[row]
    m1 = mv[1:4]
    s_a, s_inv = float(m_a[0]), float(m_inv[0])
    sum_u = m_inv[1:4] - c * s_inv
    sum_ur = (m_a[1:4] - c * s_a) - radius * sum_u
    H = np.empty((4, 4))
    H[:3, :3] = m2 - np.outer(c, m1) - np.outer(m1, c) + float(mv[0]) * np.outer(c, c)
    H[:3, 3] = H[3, :3] = sum_u
    H[3, 3] = s_a
    return H, np.append(-sum_ur, -(float(a @ dist) - radius * s_a))


def _full_pass(cloud: _Cloud, x: FloatArray, keep: np.ndarray, trim: float) -> _Pass:
    """Residuals at ``x``, the trim (its rule from the subset, started from ``keep``), then the
    normal equations over the inliers."""
    dist = cloud.distances(x[:3])
    r = dist - float(x[3])
    z = cloud.normalised(r)
    med, cut, _ = _rule_fixed_point(z[:: cloud.stride], keep, trim)
    dev = np.abs(z - med)
    mask = np.asarray(dev <= cut)
    a = cloud.weights_of(mask)
    H4, g4 = _equations(cloud, x, dist, a)
    return _Pass(x.copy(), mask, z, r, a, med, cut, H4, g4)


def _band_trim(
    cloud: _Cloud, ev: _Pass, k: int, trim: float, max_rounds: int
) -> tuple[FloatArray, np.ndarray, bool]:
    """Trim re-selection on the Gauss–Newton model of pass ``ev``: ``(x, inliers, safe)``.

    Only the points within :data:`BAND` of the pass's cut are re-evaluated; ``safe`` is False
    when the parameters or the cut moved so far that a point outside the band could have changed
    sides (the caller then re-selects in a full pass).
    """
    band = np.flatnonzero(np.abs(np.abs(ev.z - ev.med) - ev.cut) < BAND)
    pb = cloud.p[band]
    d = pb - ev.x[:3]
    dist = np.sqrt(np.einsum("ij,ij->i", d, d))
    Jb = np.column_stack([-d / dist[:, None], -np.ones(len(band))])[:, :k]
    rb = dist - ev.x[3]
    in0 = ev.mask[band]
    wb = cloud.weights_of(np.ones(len(band), dtype=bool), band)
    H, g = ev.H4[:k, :k], ev.g4[:k]
    keep = ev.mask[:: cloud.stride]
    m = in0
    x = ev.x.copy()
    for _ in range(max_rounds):
        change = (m.astype(np.float64) - in0) * wb
        H_m = H + (Jb * change[:, None]).T @ Jb
        g_m = g + Jb.T @ (change * rb)
        x = ev.x.copy()
        x[:k] -= np.linalg.solve(H_m, g_m)
        med, cut, keep = cloud.subset_rule(x, keep, trim)
        moved = float(np.linalg.norm(x[:3] - ev.x[:3]) + abs(x[3] - ev.x[3])) * cloud.max_root_w
        if moved + abs(med - ev.med) + abs(cut - ev.cut) >= BAND:
            return x, ev.mask, False
        db = pb - x[:3]
        zb = cloud.normalised(np.sqrt(np.einsum("ij,ij->i", db, db)) - x[3], band)
        new = np.abs(zb - med) <= cut
        if np.array_equal(new, m):
            break
        m = new
    mask = ev.mask.copy()
    mask[band] = m
    return x, mask, True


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
    max_passes: int = 20,
) -> FullFit:
    """Carry a sample's fit ``(centre, radius)`` and trim ``rule`` (median, cut) to the cloud ``p``.

    Each pass evaluates the trim and the normal equations at the current parameters; it stops
    when the inlier set is the one the pass started from and the step is below ``tolerance`` mm
    (the parameters returned are those of that pass), or after ``max_passes``. Between passes
    the trim is iterated on the pass's model (at most ``max_rounds`` re-selections, see the
    module). ``weights`` (N,), mean about 1, are the inverse variances of the residuals (None:
    equal). With the radius fixed, the free-radius optimum on the same inliers follows (the size
    check), by Gauss–Newton from the fixed-radius solution.
    """
    cloud = _Cloud(p, weights)
    k = 3 if fix_radius else 4
    x = np.append(np.asarray(centre, dtype=np.float64), radius)
    d = cloud.subset - x[:3]
    z0 = cloud.normalised(np.sqrt(np.einsum("ij,ij->i", d, d)) - x[3], slice(None, None, cloud.stride))
    keep = np.abs(z0 - rule[0]) <= rule[1]
    base: np.ndarray | None = None
    passes, stable, converged = 0, False, False
    while True:
        passes += 1
        ev = _full_pass(cloud, x, keep if base is None else base[:: cloud.stride], trim)
        stable = base is not None and bool(np.array_equal(ev.mask, base))
        step = np.linalg.solve(ev.H4[:k, :k], -ev.g4[:k])
        if (stable and float(np.linalg.norm(step)) < tolerance) or passes >= max_passes:
            converged = stable and float(np.linalg.norm(step)) < tolerance
            break
        x, base, safe = _band_trim(cloud, ev, k, trim, max_rounds)
        if not safe:
            x, base = ev.x.copy(), ev.mask
            x[:k] += step
    n_in = int(np.count_nonzero(ev.mask))
    s2 = float((ev.a * ev.r) @ ev.r) / max(n_in - k, 1)
    r_in = ev.r[ev.mask]
    free = float(ev.x[3]) if not fix_radius else _free_radius(cloud, ev)
    return FullFit(
        centre=ev.x[:3].copy(),
        radius=float(ev.x[3]),
        JtJ=ev.H4[:k, :k].copy(),
        inliers=ev.mask,
        s2=s2,
        form_rms=float(np.sqrt(np.mean(r_in * r_in))),
        free_radius=free,
        passes=passes,
        stable=stable,
        converged=converged,
    )


def _free_radius(cloud: _Cloud, ev: _Pass, max_steps: int = 50) -> float:
    """The free-radius optimum's radius on the inliers and weights of the fixed-radius pass ``ev``.

    Gauss–Newton from ``ev.x``; a step ``δ`` is final when its second-order error ``|δ|²/R`` is
    below :data:`CHECK_TOLERANCE` (the first one, for a sphere of the nominal size), else the
    normal equations are re-evaluated at the new point on the same inliers.
    """
    x, H, g = ev.x.copy(), ev.H4, ev.g4
    for _ in range(max_steps):
        step = np.linalg.solve(H, -g)
        x += step
        size = float(np.linalg.norm(step))
        if size * size / max(x[3], 1e-300) < CHECK_TOLERANCE or size < CHECK_TOLERANCE:
            break
        H, g = _equations(cloud, x, cloud.distances(x[:3]), ev.a)
    return float(x[3])
