"""Cramér–Rao bounds of a sphere centre: points uniform over a cap, or any points with per-point noise."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array


@dataclass(frozen=True)
class CentreBound:
    """Smallest standard deviations an unbiased centre estimate can have.

    Attributes
    ----------
    lateral : mm, σ of each of the two centre coordinates across the cap's axis.
    axial : mm, σ of the centre coordinate along the cap's axis.
    radius : mm, σ of the radius (0 when the radius is known).
    """

    lateral: float
    axial: float
    radius: float

    @property
    def total(self) -> float:
        """mm, ``√(2·lateral² + axial²)``: the bound on the RMS length of the centre error."""
        return float(np.sqrt(2.0 * self.lateral**2 + self.axial**2))


def centre_crb(n: int, half_angle: float, sigma: float, *, fix_radius: bool = True) -> CentreBound:
    """Cramér–Rao bound for a sphere centre from ``n`` points uniform (by area) over a cap.

    With ``c = cos(half_angle)`` and Gaussian noise ``sigma`` along the surface normal, the Fisher
    information is ``(n/σ²)·E[u uᵀ]`` (with ``[u, 1]`` when the radius is free), whose cap
    averages give (independent of the radius)

    - lateral: ``(σ/√n)·√(6 / ((1 − c)(2 + c)))``;
    - axial, radius known: ``(σ/√n)·√(3 / (1 + c + c²))``;
    - axial, radius free: ``(σ/√n)·√12 / (1 − c)``;
    - radius: ``(σ/√n)·2√(1 + c + c²) / (1 − c)``.

    Parameters
    ----------
    n : number of points, ≥ 1.
    half_angle : rad, the cap's half-angle seen from the centre, in (0, π].
    sigma : mm, noise along the normal, ≥ 0.
    fix_radius : whether the radius is known.

    Returns
    -------
    CentreBound
        Lateral and axial centre σ and the radius σ, in mm.

    Raises
    ------
    ValueError
        If ``n``, ``half_angle`` or ``sigma`` is out of range.
    """
    if n < 1:
        raise ValueError(f"n: expected a point count >= 1, got {n}")
    if not 0.0 < half_angle <= np.pi:
        raise ValueError(f"half_angle: expected rad in (0, π], got {half_angle}")
    if not sigma >= 0.0:
        raise ValueError(f"sigma: expected a noise σ >= 0 in mm, got {sigma}")
    c = float(np.cos(half_angle))
    s = sigma / np.sqrt(n)
    lateral = s * np.sqrt(6.0 / ((1.0 - c) * (2.0 + c)))
    if fix_radius:
        return CentreBound(lateral, s * np.sqrt(3.0 / (1.0 + c + c * c)), 0.0)
    return CentreBound(lateral, s * np.sqrt(12.0) / (1.0 - c), s * 2.0 * np.sqrt(1.0 + c + c * c) / (1.0 - c))


def centre_covariance_bound(
    points: Any, centre: Any, variance: Any, *, fix_radius: bool = True
) -> FloatArray:
    """Cramér–Rao bound (3, 3) mm² of a sphere centre from points with per-point noise.

    With each point's error of variance ``σᵢ²`` along its surface normal ``uᵢ`` (the part of
    the error along the surface carries no information on the sphere), the Fisher information is
    ``Σ uᵢuᵢᵀ/σᵢ²`` (with ``[uᵢ, 1]`` when the radius is free); its inverse, restricted to the
    centre, is the bound. For a noise model ``σᵢ² = ScannerNoise.residual_variance``.

    Parameters
    ----------
    points : (N, 3) mm, the points on the sphere (exact positions, or measured ones: the bound
        changes to second order), in the frame of ``centre``.
    centre : (3,) mm, the sphere's centre.
    variance : (N,) mm², each point's error variance along the normal (> 0).
    fix_radius : whether the radius is known.

    Returns
    -------
    (3, 3) mm², the smallest covariance an unbiased centre estimate can have; ``√trace`` is the
    bound on the RMS length of the centre error.

    Raises
    ------
    ValueError
        If the shapes disagree, an entry is not finite, a variance is not positive, or the
        points do not determine the centre (singular information).
    """
    p = as_array(points, (None, 3), "points")
    c = as_array(centre, (3,), "centre")
    v = as_array(variance, (len(p),), "variance")
    if not np.all(v > 0):
        raise ValueError("variance: expected every point's σ² > 0 mm²")
    d = p - c
    u = d / np.linalg.norm(d, axis=1)[:, None]
    J = u if fix_radius else np.column_stack([u, np.ones(len(u))])
    info = np.einsum("ij,i,ik->jk", J, 1.0 / v, J)
    if np.linalg.cond(info) > 1e12:
        raise ValueError("points: the information matrix is singular; they do not determine the centre")
    return np.asarray(np.linalg.inv(info)[:3, :3])
