"""Scans into the flange frame: ``p_E = T_E_S(q) · p_S``, ``T_E_S = inv(T_S_B · T_B_E(q))`` (seed eq. 2)."""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray, as_array, as_batch
from libcal.cell import CellModel
from libcal.frames import invert


def scan_to_flange(
    model: CellModel, points_S: FloatArray, pose_index: np.ndarray, q: FloatArray
) -> FloatArray:
    """Map the clouds of all poses from {S} into {E} with ``model`` at the poses' joint readings.

    Parameters
    ----------
    model : the calibrated cell (robot DH table and ``T_S_B``).
    points_S : (M, 3) mm in {S}.
    pose_index : (M,) int in [0, K), the pose each point was measured at.
    q : (K, n) joint readings at the poses, rad.

    Returns
    -------
    (M, 3) the points in {E}, mm, merged (same order as ``points_S``).
    """
    q = as_batch(q, (model.robot.n_joints,), "q")
    p = as_array(points_S, (None, 3), "points_S")
    idx = np.asarray(pose_index)
    if idx.shape != (len(p),) or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"pose_index: expected integer shape ({len(p)},), got {idx.dtype} {idx.shape}")
    if len(idx) and (idx.min() < 0 or idx.max() >= len(q)):
        raise ValueError(f"pose_index: entries must lie in [0, {len(q) - 1}], got [{idx.min()}, {idx.max()}]")
    T_E_S = invert(model.T_S_E(q))
    out = np.empty_like(p)
    order = np.argsort(idx, kind="stable")
    bounds = np.searchsorted(idx[order], np.arange(len(q) + 1))
    for k in range(len(q)):
        sel = order[bounds[k] : bounds[k + 1]]
        out[sel] = p[sel] @ T_E_S[k, :3, :3].T + T_E_S[k, :3, 3]
    return out
