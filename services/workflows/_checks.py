"""Checks the workflows share."""

from __future__ import annotations

from libcal import FloatArray
from libcal.identification import CalibrationResult


def require_same_robot(result: CalibrationResult, q: FloatArray, name: str) -> None:
    """Raise ``ValueError`` naming ``name`` unless joint readings ``q`` ``(N, n)`` fit ``result``'s robot."""
    n = result.model.robot.n_joints
    if q.ndim != 2 or q.shape[1] != n:
        raise ValueError(f"{name}: the result's robot has {n} joints, the poses have {q.shape[-1]}")
