"""Orientations as controllers and files write them ↔ rotation matrices, in numpy alone.

One place for every convention a cell meets: quaternions (x, y, z, w), ABB's w-first quaternions,
KUKA's A, B, C (degrees, R = Rz(A)·Ry(B)·Rx(C), intrinsic Z-Y'-X'') and FANUC's W, P, R
(degrees, fixed X-Y-Z: R = Rz(R)·Ry(P)·Rx(W)). Batch-first: rotations ``(N, 3, 3)``. numpy only,
so that reading a dataset does not import scipy.spatial (half a second of every command).
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray, as_batch
from libcal.frames import euler_xyz_deg_to_matrix

#: Quaternions of a smaller norm than this are refused (no rotation to normalise to).
_MIN_NORM = 1e-9


def quaternion_to_matrix(q_xyzw: FloatArray) -> FloatArray:
    """Quaternions ``(N, 4)`` ``(x, y, z, w)`` → rotations ``(N, 3, 3)``, normalised first.

    Raises
    ------
    ValueError
        A quaternion of (near) zero norm.
    """
    q = as_batch(q_xyzw, (4,), "q_xyzw")
    norm = np.linalg.norm(q, axis=1)
    if np.any(norm < _MIN_NORM):
        raise ValueError("q: quaternion of zero norm")
    x, y, z, w = (q / norm[:, None]).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )


def matrix_to_quaternion(R: FloatArray) -> FloatArray:
    """Rotations ``(N, 3, 3)`` → unit quaternions ``(N, 4)`` ``(x, y, z, w)`` with w ≥ 0.

    Shepperd's method: from the largest of the four squared components, so no division by a
    small number.
    """
    Rb = as_batch(R, (3, 3), "R")
    tr = np.trace(Rb, axis1=1, axis2=2)
    d = np.stack([Rb[:, 0, 0], Rb[:, 1, 1], Rb[:, 2, 2], tr], axis=1)
    k = np.argmax(d, axis=1)
    q = np.empty((len(Rb), 4))
    for i in range(4):
        m = k == i
        if not m.any():
            continue
        r = Rb[m]
        if i == 3:
            s = 2.0 * np.sqrt(1.0 + tr[m])
            xyz = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], 1)
            q[m] = np.concatenate([xyz / s[:, None], s[:, None] / 4], axis=1)
            continue
        j, h = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(np.maximum(1.0 + r[:, i, i] - r[:, j, j] - r[:, h, h], 0.0))
        out = np.empty((len(r), 4))
        out[:, i] = s / 4
        out[:, j] = (r[:, j, i] + r[:, i, j]) / s
        out[:, h] = (r[:, h, i] + r[:, i, h]) / s
        out[:, 3] = (r[:, h, j] - r[:, j, h]) / s
        q[m] = out
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.asarray(q * np.where(q[:, 3:] < 0, -1.0, 1.0))


def abb_quaternion_to_matrix(q: FloatArray) -> FloatArray:
    """ABB quaternions ``(N, 4)`` ``[q1, q2, q3, q4] = [w, x, y, z]`` → rotations ``(N, 3, 3)``,
    normalised first; ValueError for a quaternion of (near) zero norm."""
    qb = as_batch(q, (4,), "q")
    return quaternion_to_matrix(np.concatenate([qb[:, 1:], qb[:, :1]], axis=1))


def matrix_to_abb_quaternion(R: FloatArray) -> FloatArray:
    """Rotations ``(N, 3, 3)`` → ABB quaternions ``(N, 4)`` ``[w, x, y, z]`` with q1 = w ≥ 0."""
    xyzw = matrix_to_quaternion(R)
    return np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)


def kuka_abc_to_matrix(abc_deg: FloatArray) -> FloatArray:
    """KUKA ``[A, B, C]`` ``(N, 3)`` degrees → rotations ``(N, 3, 3)``, ``R = Rz(A)·Ry(B)·Rx(C)``."""
    abc = as_batch(abc_deg, (3,), "abc_deg")
    return euler_xyz_deg_to_matrix(abc[:, ::-1])


def matrix_to_kuka_abc(R: FloatArray) -> FloatArray:
    """Rotations ``(N, 3, 3)`` → KUKA ``[A, B, C]`` ``(N, 3)`` degrees (KUKA's FRAME/POS/E6POS).

    B in [−90°, 90°], A and C in (−180°, 180°]; at B = ±90° (gimbal lock) C is 0 and A carries
    the whole rotation about z.
    """
    Rb = as_batch(R, (3, 3), "R")
    B = np.arctan2(-Rb[:, 2, 0], np.hypot(Rb[:, 0, 0], Rb[:, 1, 0]))
    locked = np.hypot(Rb[:, 0, 0], Rb[:, 1, 0]) < 1e-12
    A = np.where(locked, np.arctan2(-Rb[:, 0, 1], Rb[:, 1, 1]), np.arctan2(Rb[:, 1, 0], Rb[:, 0, 0]))
    C = np.where(locked, 0.0, np.arctan2(Rb[:, 2, 1], Rb[:, 2, 2]))
    return np.asarray(np.degrees(np.stack([A, B, C], axis=1)), dtype=np.float64)


def fanuc_wpr_to_matrix(wpr_deg: FloatArray) -> FloatArray:
    """FANUC ``[W, P, R]`` ``(N, 3)`` degrees (fixed X-Y-Z: ``Rz(R)·Ry(P)·Rx(W)``) → ``(N, 3, 3)``."""
    return euler_xyz_deg_to_matrix(as_batch(wpr_deg, (3,), "wpr_deg"))


def matrix_to_fanuc_wpr(R: FloatArray) -> FloatArray:
    """Rotations ``(N, 3, 3)`` → FANUC ``[W, P, R]`` ``(N, 3)`` degrees, P in [−90°, 90°]."""
    return matrix_to_kuka_abc(R)[:, ::-1]
