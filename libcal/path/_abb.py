"""ABB conventions, converted only here: quaternions w-first (q1 = w), angles in degrees, confdata."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from libcal._validation import FloatArray, as_batch


def matrix_to_abb_quaternion(R: FloatArray) -> FloatArray:
    """Rotations ``(N, 3, 3)`` → ABB quaternions ``(N, 4)`` ``[q1, q2, q3, q4] = [w, x, y, z]``, q1 ≥ 0."""
    Rb = as_batch(R, (3, 3), "R")
    xyzw = Rotation.from_matrix(Rb).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    return np.asarray(wxyz * np.where(wxyz[:, :1] < 0, -1.0, 1.0))


def abb_quaternion_to_matrix(q: FloatArray) -> FloatArray:
    """ABB quaternions ``(N, 4)`` w-first → rotations ``(N, 3, 3)``; normalised first.

    Raises
    ------
    ValueError
        If a quaternion has (near) zero norm.
    """
    qb = as_batch(q, (4,), "q")
    norm = np.linalg.norm(qb, axis=1)
    if np.any(norm < 1e-9):
        raise ValueError("q: quaternion of zero norm")
    return np.asarray(
        Rotation.from_quat(np.concatenate([qb[:, 1:], qb[:, :1]], axis=1) / norm[:, None]).as_matrix()
    )


def confdata(q: FloatArray) -> np.ndarray:
    """ABB ``confdata`` ``(N, 4)`` int ``[cf1, cf4, cf6, cfx]`` for IRB readings ``q`` ``(N, 6)`` rad.

    cf1, cf4, cf6 are the quadrants (floor of angle / 90°) of axes 1, 4 and 6; cfx is 0 or 1 by
    the sign of axis 5 (the wrist-flip bit), the arm configuration being fixed along a path.
    """
    qb = as_batch(q, (6,), "q")
    quad = np.floor(qb[:, [0, 3, 5]] / (np.pi / 2)).astype(np.int64)
    cfx = (qb[:, 4] < 0).astype(np.int64)
    return np.concatenate([quad, cfx[:, None]], axis=1)
