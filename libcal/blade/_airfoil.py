"""Airfoil sections: a NACA 4-digit-style camber line and thickness, closed trailing edge.

The section lies in its own (x, y) plane with the chord along x from the leading edge (x = 0) to
the trailing edge (x = chord); the suction side is y > camber, the pressure side y < camber.
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray

#: NACA 4-digit thickness coefficients with the closed-trailing-edge last term (−0.1036).
_THICKNESS_COEFFS = (0.2969, -0.1260, -0.3516, 0.2843, -0.1036)


def chord_position(u: FloatArray) -> FloatArray:
    """Chord fraction ``x/c`` from the surface parameter ``u`` ∈ [0, 1] (cosine spacing)."""
    return np.asarray(0.5 * (1.0 - np.cos(np.pi * np.asarray(u, dtype=np.float64))))


def section_points(
    u: FloatArray,
    side: FloatArray,
    chord: FloatArray,
    thickness: FloatArray,
    camber: FloatArray,
    camber_at: float,
) -> FloatArray:
    """Points of airfoil sections ``(..., 2)`` mm in the section plane (broadcast over all arguments).

    Parameters
    ----------
    u : surface parameter ∈ [0, 1] from the leading edge (0) to the trailing edge (1).
    side : +1 for the suction side (upper), −1 for the pressure side (lower).
    chord : chord length, mm.
    thickness : maximum thickness over chord (e.g. 0.12).
    camber : maximum camber over chord (e.g. 0.06).
    camber_at : chord fraction of the maximum camber, in (0, 1).
    """
    x = chord_position(u)
    a0, a1, a2, a3, a4 = _THICKNESS_COEFFS
    sx = np.sqrt(np.maximum(x, 0.0))
    yt = 5.0 * thickness * (a0 * sx + x * (a1 + x * (a2 + x * (a3 + x * a4))))
    p = camber_at
    front = x < p
    back = camber / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2)
    yc = np.where(front, camber / p**2 * (2 * p * x - x**2), back)
    dyc = np.where(front, 2 * camber / p**2 * (p - x), 2 * camber / (1 - p) ** 2 * (p - x))
    th = np.arctan(dyc)
    xs = x - side * yt * np.sin(th)
    ys = yc + side * yt * np.cos(th)
    return np.stack(np.broadcast_arrays(xs * chord, ys * chord), axis=-1)
