"""Controllers' flange orientations, converted only here: quaternions, KUKA A,B,C and FANUC W,P,R.

- quaternion ``(x, y, z, w)``: the project's convention (scalar last).
- ABB quaternion ``q1..q4 = (w, x, y, z)``: scalar first (``libcal.path`` holds the conversion).
- KUKA ``A, B, C`` in degrees: intrinsic Z-Y'-X'' — rotate A about z, then B about the new y,
  then C about the newest x: ``R = Rz(A)·Ry(B)·Rx(C)``.
- FANUC ``W, P, R`` in degrees: fixed (extrinsic) X-Y-Z — W about the fixed x, then P about the
  fixed y, then R about the fixed z: ``R = Rz(R)·Ry(P)·Rx(W)``.

So KUKA (A, B, C) and FANUC (W, P, R) = (C, B, A) name the same rotation. Every function maps
batches ``(N, 3)`` / ``(N, 4)`` ↔ rotation matrices ``(N, 3, 3)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from libcal import FloatArray
from libcal._validation import as_batch
from libcal.orientations import (
    abb_quaternion_to_matrix,
    fanuc_wpr_to_matrix,
    kuka_abc_to_matrix,
    matrix_to_abb_quaternion,
    matrix_to_fanuc_wpr,
    matrix_to_kuka_abc,
    matrix_to_quaternion,
    quaternion_to_matrix,
)

FlangeConvention = Literal["quaternion", "abb-quaternion", "kuka-abc", "fanuc-wpr"]


#: Convention → (rotation from its columns, its columns from a rotation).
ORIENTATIONS = {
    "quaternion": (quaternion_to_matrix, matrix_to_quaternion),
    "abb-quaternion": (abb_quaternion_to_matrix, matrix_to_abb_quaternion),
    "kuka-abc": (kuka_abc_to_matrix, matrix_to_kuka_abc),
    "fanuc-wpr": (fanuc_wpr_to_matrix, matrix_to_fanuc_wpr),
}


def flange_poses(
    position_mm: FloatArray, orientation: FloatArray, convention: FlangeConvention
) -> FloatArray:
    """Flange poses ``T_B_E`` ``(N, 4, 4)`` from positions ``(N, 3)`` mm in {B} and the
    controller's orientation columns ``(N, 3)`` or ``(N, 4)`` in ``convention``."""
    p = as_batch(position_mm, (3,), "position_mm")
    T = np.tile(np.eye(4), (len(p), 1, 1))
    T[:, :3, :3] = ORIENTATIONS[convention][0](orientation)
    T[:, :3, 3] = p
    return T
