"""The door check shared by the sphere fitters: an (N, 3) finite cloud that can carry a sphere."""

from __future__ import annotations

from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array

#: Singular values of the centred cloud below this fraction of the largest mean "no extent".
_FLATNESS_TOLERANCE = 1e-6
#: Large clouds are first checked on an evenly strided sample of about this many points, and in
#: full only if the sample looks flat.
_SPREAD_SAMPLE = 10_000


def _spread(p: FloatArray) -> FloatArray:
    """Singular values (3,), descending, of the centred cloud ``p`` ``(N, 3)``."""
    q = p - p.mean(axis=0)
    eig: FloatArray = np.linalg.eigvalsh(np.einsum("ij,ik->jk", q, q))
    return np.sqrt(np.clip(eig, 0.0, None))[::-1]


def check_cloud(points: Any, name: str = "points") -> FloatArray:
    """Return ``points`` as a float64 ``(N, 3)`` array with N ≥ 4 that is not collinear or planar.

    Raises
    ------
    ValueError
        Naming ``name``, the expected and the received shape; or non-finite entries; or a cloud
        whose points coincide, lie on a line or lie in a plane (no sphere is determined).
    """
    p = as_array(points, (None, 3), name)
    if len(p) < 4:
        raise ValueError(f"{name}: expected shape (N, 3) with N >= 4, got {p.shape}")
    spread = _spread(p[:: max(1, len(p) // _SPREAD_SAMPLE)])
    if spread[2] <= _FLATNESS_TOLERANCE * spread[0]:
        spread = _spread(p)
    if spread[0] == 0.0:
        raise ValueError(f"{name}: all {len(p)} points coincide")
    if spread[1] <= _FLATNESS_TOLERANCE * spread[0]:
        raise ValueError(f"{name}: the {len(p)} points are collinear")
    if spread[2] <= _FLATNESS_TOLERANCE * spread[0]:
        raise ValueError(f"{name}: the {len(p)} points are coplanar")
    return p
