"""Seed eq. (1), ``T_T_W = T_T_B · T_B_E · T_E_W``, solved for the flange pose of every waypoint."""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray, as_batch, as_transform
from libcal.blade import GrindingPath
from libcal.frames import invert
from libcal.path._tool import T_T_P_CONTACT


def flange_targets(
    path: GrindingPath, T_E_W: FloatArray, T_T_B: FloatArray, T_T_P: FloatArray | None = None
) -> FloatArray:
    """Flange poses ``T_B_E`` ``(N, 4, 4)`` mm that bring each waypoint's contact frame onto the tool.

    From eq. (1) with ``T_T_W · T_W_P = T_T_P``:
    ``T_B_E = inv(T_T_B) · T_T_P · inv(T_E_W · T_W_P)``.

    Parameters
    ----------
    path : waypoints ``T_W_P`` in {W}.
    T_E_W : (4, 4) the blade's clamping (from registration), mm; or (N, 4, 4), one per waypoint
        (the clamping as the calibrated model sees it near each waypoint, :func:`waypoint_clampings`).
    T_T_B : (4, 4) the robot base in the tool frame (cell configuration), mm.
    T_T_P : (4, 4) desired contact frame in {T}; default :data:`T_T_P_CONTACT`.
    """
    if np.ndim(T_E_W) == 3:
        T_E_W = as_batch(T_E_W, (4, 4), "T_E_W")
        if len(T_E_W) != len(path):
            raise ValueError(f"T_E_W: {len(T_E_W)} clampings for {len(path)} waypoints")
    else:
        T_E_W = as_transform(T_E_W, "T_E_W")
    T_T_B = as_transform(T_T_B, "T_T_B")
    contact = T_T_P_CONTACT if T_T_P is None else as_transform(T_T_P, "T_T_P")
    return np.asarray(invert(T_T_B) @ contact @ invert(T_E_W @ path.T_W_P))
