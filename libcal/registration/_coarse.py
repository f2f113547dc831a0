"""Starting alignments: the prior, the principal axes of scan and model (four proper sign choices)
and RANSAC over FPFH feature matches — each only a hypothesis, judged after the fine fit."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from libcal._open3d import fpfh_features, ransac_on_features
from libcal._validation import FloatArray
from libcal.frames import make_transform, transform_points
from libcal.registration._model import RegistrationModel, principal_axes

#: Proper (det +1) sign flips of a principal-axes frame.
_FLIPS = (
    np.diag([1.0, 1.0, 1.0]),
    np.diag([1.0, -1.0, -1.0]),
    np.diag([-1.0, 1.0, -1.0]),
    np.diag([-1.0, -1.0, 1.0]),
)


def principal_axes_candidates(model: RegistrationModel, points_E: FloatArray) -> FloatArray:
    """Candidates ``T_W_E`` ``(4, 4, 4)``: the scan's principal axes onto the model's, 4 proper sign choices.

    ``points_E`` (N, 3) mm is the scan in {E}. A blade's span, chord and thickness extents differ
    enough for the axes to be well defined; which way each points is not, hence the four candidates.
    """
    c, A = principal_axes(points_E)
    out = []
    for D in _FLIPS:
        R = model.axes @ D @ A.T
        out.append(make_transform(R, model.centroid - R @ c))
    return np.asarray(out)


def feature_candidates(
    model: RegistrationModel, points_E: FloatArray, max_iterations: int, seeds: Sequence[int]
) -> FloatArray:
    """``T_W_E`` (K, 4, 4): one RANSAC over mutual FPFH matches of the scan (N, 3) mm {E} to the
    model per seed of ``seeds`` (K,), the scan's descriptors computed once.

    Clutter only adds wrong matches, which RANSAC outvotes (a run misses now and then, hence a
    few); each pose is good to about the feature grid (:attr:`RegistrationModel.feature_voxel`),
    for the later stages to refine.
    """
    src = fpfh_features(points_E, model.feature_voxel)
    target = (model.feature_points, model.features)
    distance = 1.5 * model.feature_voxel
    out = [ransac_on_features(src, target, distance, max_iterations, seed)[0] for seed in seeds]
    return np.asarray(out).reshape(-1, 4, 4)


def within_extent(
    model: RegistrationModel, T_W_E: FloatArray, points_E: FloatArray, margin: float
) -> np.ndarray:
    """Mask (N,) of the points (N, 3) mm {E} inside the model's box at ``T_W_E``, grown by ``margin`` mm.

    The segmentation by the CAD's extent: a fixture or a belt beyond the part's box is not the part.
    """
    x = transform_points(T_W_E, points_E)
    lo = model.mesh.vertices.min(axis=0) - margin
    hi = model.mesh.vertices.max(axis=0) + margin
    return np.asarray(np.all((x >= lo) & (x <= hi), axis=1))


def segmented_axes_candidates(
    model: RegistrationModel, points_E: FloatArray, T_W_E: FloatArray, margin: float
) -> FloatArray:
    """Principal-axes candidates (4, 4, 4) of only the points within the model's extent at ``T_W_E``."""
    inside = within_extent(model, T_W_E, points_E, margin)
    if inside.sum() < 100:
        return np.zeros((0, 4, 4))
    return principal_axes_candidates(model, points_E[inside])
