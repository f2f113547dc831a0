"""The scanner's noise model: σ along the view ray and across it, each linear in depth.

A triangulating scanner measures along its view rays with a σ that grows with depth (the seed
paper's Cognex DS1000: 0.007 mm near, 0.040 mm far, "resolution Z") and scatters laterally by a
fraction of its sampling pitch. A point ``p`` on a surface with unit normal ``u``, seen along the
unit ray ``v`` from the scanner's origin, is off the surface by a residual of variance

``σ²(p) = σ_ray²(z)·(u·v)² + σ_lat²(z)·(1 − (u·v)²)``, ``z = (p − origin)·axis`` its depth,

the variance the weighted sphere fit divides by (and :func:`~libcal.fitting.centre_covariance_bound`
builds its bound from).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array


def _pair(value: Any, name: str) -> tuple[float, float]:
    """``(near, far)`` from one value or two, each finite and ≥ 0."""
    pair = tuple(float(v) for v in np.broadcast_to(np.asarray(value, dtype=np.float64), (2,)))
    if not all(np.isfinite(pair)) or min(pair) < 0:
        raise ValueError(f"{name}: expected two finite mm values >= 0 (near, far), got {value!r}")
    return pair[0], pair[1]


@dataclass(frozen=True)
class ScannerNoise:
    """Per-point noise of a scanner in its own frame {S}.

    Attributes
    ----------
    sigma_ray : (near, far) mm, σ along the view ray at the near and far depth.
    sigma_lateral : (near, far) mm, σ across the ray at the near and far depth.
    depth : (near, far) mm, the depths the σ are given at (linear in between, clamped outside).
    origin : (3,) mm, the scanner's projection centre in {S} (the origin for the project's scanners).
    axis : (3,) the unit view direction in {S} (+z_S).

    The defaults are the simulated scanner's (:class:`~libcal.simulation.LaserScanner`: DS1000
    σ along the ray, lateral jitter pitch/√12 for the 0.07–0.15 mm pitch, 150–350 mm depth).
    """

    sigma_ray: tuple[float, float] = (0.007, 0.040)
    sigma_lateral: tuple[float, float] = (0.0202, 0.0433)
    depth: tuple[float, float] = (150.0, 350.0)
    origin: FloatArray = field(default_factory=lambda: np.zeros(3))
    axis: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma_ray", _pair(self.sigma_ray, "sigma_ray"))
        object.__setattr__(self, "sigma_lateral", _pair(self.sigma_lateral, "sigma_lateral"))
        near, far = _pair(self.depth, "depth")
        if not far > near:
            raise ValueError(f"depth: expected near < far in mm, got {self.depth!r}")
        object.__setattr__(self, "depth", (near, far))
        origin = as_array(self.origin, (3,), "origin").copy()
        axis = as_array(self.axis, (3,), "axis").copy()
        norm = float(np.linalg.norm(axis))
        if norm == 0.0:
            raise ValueError("axis: expected a non-zero view direction, got the zero vector")
        axis /= norm
        origin.setflags(write=False)
        axis.setflags(write=False)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "axis", axis)
        if max(self.sigma_ray) == 0.0 and max(self.sigma_lateral) == 0.0:
            raise ValueError("sigma_ray, sigma_lateral: all zero leave nothing to weight by")

    def _at_depth(self, z: FloatArray, pair: tuple[float, float]) -> FloatArray:
        t = np.clip((z - self.depth[0]) / (self.depth[1] - self.depth[0]), 0.0, 1.0)
        return np.asarray(pair[0] + t * (pair[1] - pair[0]))

    def residual_variance(self, points: FloatArray, centre: FloatArray) -> FloatArray:
        """σ² (N,) mm² of ``|p − centre| − R`` for trusted points ``(N, 3)`` mm in {S}.

        The normal is the sphere's, ``u = (p − centre)/|p − centre|``. Built from matrix–vector
        products with ``p`` only (no ``(N, 3)`` temporaries), as the full-cloud fit is.
        """
        o, c = np.asarray(self.origin), np.asarray(centre, dtype=np.float64)
        pp = np.einsum("ij,ij->i", points, points)
        po, pc = points @ o, points @ c
        d_o = np.sqrt(np.maximum(pp - 2.0 * po + float(o @ o), 1e-300))
        d_c = np.sqrt(np.maximum(pp - 2.0 * pc + float(c @ c), 1e-300))
        cos = (pp - po - pc + float(c @ o)) / (d_o * d_c)
        cos2 = np.clip(cos * cos, 0.0, 1.0)
        z = points @ np.asarray(self.axis) - float(o @ self.axis)
        s_ray, s_lat = self._at_depth(z, self.sigma_ray), self._at_depth(z, self.sigma_lateral)
        return np.asarray(s_ray**2 * cos2 + s_lat**2 * (1.0 - cos2))
