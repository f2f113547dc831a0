"""Geometric value types of the contracts: rigid transforms, 3-vectors, 3×3 covariances (mm)."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import AfterValidator, Field, FiniteFloat

#: Tolerance on ``RᵀR = I`` and the last row of a transform (as ``libcal`` uses).
RIGIDITY_TOL = 1e-6

Vector3 = Annotated[
    tuple[FiniteFloat, FiniteFloat, FiniteFloat],
    Field(description="A 3-vector (x, y, z); lengths in mm."),
]

Row4 = tuple[FiniteFloat, FiniteFloat, FiniteFloat, FiniteFloat]
Row3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]


def _check_rigid(T: tuple[Row4, Row4, Row4, Row4]) -> tuple[Row4, Row4, Row4, Row4]:
    """Accept a 4×4 homogeneous transform whose rotation block is a proper rotation."""
    M = np.asarray(T, dtype=np.float64)
    R = M[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=RIGIDITY_TOL) or np.linalg.det(R) <= 0:
        raise ValueError("rotation block (rows 0–2, columns 0–2) is not a proper rotation matrix")
    if not np.allclose(M[3], [0.0, 0.0, 0.0, 1.0], atol=RIGIDITY_TOL):
        raise ValueError(f"last row must be [0, 0, 0, 1], got {list(M[3])}")
    return T


Transform = Annotated[
    tuple[Row4, Row4, Row4, Row4],
    AfterValidator(_check_rigid),
    Field(
        description=(
            "A rigid homogeneous transform T_a_b as 4 rows of 4 numbers: it maps coordinates in "
            "frame b into frame a. Translation in mm; rotation block orthonormal with det +1."
        )
    ),
]


def _check_covariance(C: tuple[Row3, Row3, Row3]) -> tuple[Row3, Row3, Row3]:
    """Accept a symmetric positive-definite 3×3 matrix."""
    M = np.asarray(C, dtype=np.float64)
    if not np.allclose(M, M.T, rtol=1e-9, atol=1e-15):
        raise ValueError("covariance must be symmetric")
    if np.linalg.eigvalsh(M)[0] <= 0:
        raise ValueError("covariance must be positive definite")
    return C


Covariance3 = Annotated[
    tuple[Row3, Row3, Row3],
    AfterValidator(_check_covariance),
    Field(description="A symmetric positive-definite 3×3 covariance, mm²."),
]
