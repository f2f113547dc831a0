"""Input checks at the library's door: convert to float64 arrays and name the bad shape."""

from __future__ import annotations

from typing import Any

import numpy as np

from libcal._types import FloatArray as FloatArray  # re-exported: libcal's modules import it from here


def as_array(value: Any, shape: tuple[int | None, ...], name: str) -> FloatArray:
    """Return ``value`` as a float64 array of ``shape`` (``None`` = any length), or raise.

    Raises
    ------
    ValueError
        Naming ``name``, the expected and the received shape, or non-finite entries.
    """
    arr = np.asarray(value, dtype=np.float64)
    expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if arr.ndim != len(shape) or any(
        s is not None and s != got for s, got in zip(shape, arr.shape, strict=True)
    ):
        raise ValueError(f"{name}: expected shape {expected}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def as_batch(value: Any, inner: tuple[int, ...], name: str) -> FloatArray:
    """Like :func:`as_array` for a batch ``(N, *inner)``; a single item ``inner`` becomes N = 1."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == inner:
        arr = arr[None]
    return as_array(arr, (None, *inner), name)


def as_transform(value: Any, name: str) -> FloatArray:
    """Return a (4, 4) homogeneous rigid transform, checking the rotation block is orthonormal."""
    T = as_array(value, (4, 4), name)
    R = T[:3, :3]
    # np.allclose's tests written out (|a − b| ≤ atol + rtol·|b|; NaN fails): it costs ~40 µs a call,
    # and every model update of an iteration checks its transforms.
    det = _det3(R)
    if not (np.abs(R @ R.T - _EYE3) <= 1e-6 + 1e-5 * _EYE3).all() or det < 0:
        raise ValueError(f"{name}: rotation block is not a proper rotation matrix")
    if not (np.abs(T[3] - _LAST_ROW) <= 1e-8 + 1e-5 * _LAST_ROW).all():
        raise ValueError(f"{name}: last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    return T


_EYE3 = np.eye(3)
_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_EYE3.setflags(write=False)
_LAST_ROW.setflags(write=False)


def _det3(R: FloatArray) -> float:
    """Determinant of a 3 × 3 matrix by the rule of Sarrus (np.linalg.det: ~15 µs of set-up)."""
    return float(
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
