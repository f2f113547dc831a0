"""Interpolation of a timestamped pose stream on SE(3): the geodesic between neighbouring samples.

Between samples ``T_i`` (time ``t_i``) and ``T_{i+1}`` the pose at ``t`` is
``T_i · exp(s · log(T_i⁻¹ T_{i+1}))`` with ``s = (t − t_i) / (t_{i+1} − t_i)`` — constant
twist between samples (screw motion), the SE(3) exponential and logarithm of Murray, Li & Sastry,
*A Mathematical Introduction to Robotic Manipulation* (1994), eq. (2.36) and Prop. 2.9.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array
from libcal.frames import invert, make_transform, matrix_to_rotvec, rotvec_to_matrix, skew

#: rad; below it the coefficients of exp and log come from their series (truncation < 1e-17).
_SERIES = 1e-2


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(1 − cos θ)/θ²`` and ``(θ − sin θ)/θ³``, ``theta`` (...,); below ``_SERIES`` rad by their
    Taylor series to θ⁴ (the closed forms cancel there: at θ = 1e-6 they lose 4 digits)."""
    small = theta < _SERIES
    safe = np.where(small, 1.0, theta)
    t2 = theta**2
    b = np.where(small, 0.5 - t2 / 24.0 + t2**2 / 720.0, (1.0 - np.cos(safe)) / safe**2)
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2**2 / 5040.0, (safe - np.sin(safe)) / safe**3)
    return b, c


def se3_log(T: FloatArray) -> FloatArray:
    """Twists ``(..., 6)`` = (v mm, ω rad) with ``se3_exp(se3_log(T)) == T`` for ``T`` (..., 4, 4).

    The rotation angle must be below π (the logarithm is unique there); inputs are trusted.
    """
    w = matrix_to_rotvec(T[..., :3, :3])
    theta = np.linalg.norm(w, axis=-1)
    K = skew(w)
    small = theta < _SERIES
    safe = np.where(small, 1.0, theta)
    half = safe / 2.0
    t2 = theta**2
    # V⁻¹ = I − K/2 + (1/θ²)(1 − (θ/2)·cot(θ/2)) K²
    d = np.where(small, 1.0 / 12.0 + t2 / 720.0 + t2**2 / 30240.0, (1.0 - half / np.tan(half)) / safe**2)
    V_inv = np.eye(3) - 0.5 * K + d[..., None, None] * (K @ K)
    v = np.einsum("...ij,...j->...i", V_inv, T[..., :3, 3])
    return np.concatenate([v, w], axis=-1)


def se3_exp(xi: FloatArray) -> FloatArray:
    """Rigid transforms ``(..., 4, 4)`` of twists ``(..., 6)`` = (v mm, ω rad); inputs are trusted."""
    v, w = xi[..., :3], xi[..., 3:]
    theta = np.linalg.norm(w, axis=-1)
    K = skew(w)
    b, c = _coefficients(theta)
    V = np.eye(3) + b[..., None, None] * K + c[..., None, None] * (K @ K)
    return make_transform(rotvec_to_matrix(w), np.einsum("...ij,...j->...i", V, v))


def check_stream(times: Any, T: Any, name: str = "T") -> tuple[FloatArray, FloatArray]:
    """A pose stream at the door: times ``(N,)`` s strictly increasing, poses ``(N, 4, 4)``.

    Raises
    ------
    ValueError
        Naming the field: wrong shapes, fewer than 2 samples, non-finite values, or times that do
        not increase (the first offending sample).
    """
    t = as_array(times, (None,), "times")
    P = as_array(T, (len(t), 4, 4), name)
    if len(t) < 2:
        raise ValueError(f"times: a pose stream needs at least 2 samples, got {len(t)}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        i = int(bad[0])
        raise ValueError(
            f"times: must increase strictly, sample {i + 1} at {t[i + 1]:.6f} s follows {t[i]:.6f} s"
        )
    return t, P


def interpolate_poses(times: Any, T: Any, query: Any) -> FloatArray:
    """Poses ``(M, 4, 4)`` at ``query`` times, interpolated on SE(3) from a stream.

    Parameters
    ----------
    times : (N,) s, N ≥ 2, strictly increasing sample times of the stream (one clock).
    T : (N, 4, 4) the stream's poses, e.g. ``T_B_E`` in {B}, mm.
    query : (M,) s, times on the same clock inside ``[times[0], times[-1]]``.

    Returns
    -------
    (M, 4, 4) poses in the stream's frame; exactly ``T[i]`` at ``times[i]``.

    Raises
    ------
    ValueError
        Bad stream (see :func:`check_stream`), a non-finite query, or a query outside the stream
        (no extrapolation: the message names the first such time and the covered span).
    """
    t, P = check_stream(times, T)
    q = as_array(query, (None,), "query")
    outside = np.flatnonzero((q < t[0]) | (q > t[-1]))
    if len(outside):
        j = int(outside[0])
        raise ValueError(
            f"query: time {q[j]:.6f} s is outside the pose stream [{t[0]:.6f}, {t[-1]:.6f}] s "
            f"({len(outside)} of {len(q)} queries)"
        )
    i = np.clip(np.searchsorted(t, q, side="right") - 1, 0, len(t) - 2)
    s = (q - t[i]) / (t[i + 1] - t[i])
    delta = se3_log(invert(P[i]) @ P[i + 1])
    return np.asarray(P[i] @ se3_exp(s[:, None] * delta))
