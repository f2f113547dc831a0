"""Pose-local clampings: the blade's ``T_E_W`` as the calibrated model sees it at each check pose.

A calibration identified from sphere centres in the scanner's small volume predicts the flange's
pose best where it was measured; at the grinding postures its error varies with the pose, and the
contact points sit up to a metre out on the flange, so the flange's orientation error weighs with
that lever. A scan taken near a grinding posture measures the clamping *through the same model at
that posture*: eq. (1) then uses the model on both sides of one motion, and its error there cancels.
The merged multi-view registration stays the reference; each check view only moves it locally.

One view alone does not pin a twisted blade (a screw along the span nearly maps the airfoil onto
itself: condition numbers ~1e6), so each view's fit is a MAP estimate with the global registration
as its prior: the view moves the clamping in the directions it measures, the prior holds the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array, as_batch, as_transform
from libcal.cell import CellModel
from libcal.frames import invert, transform_points
from libcal.registration._mapping import scan_to_flange
from libcal.registration._model import RegistrationModel
from libcal.registration._register import _fine, _nearest
from libcal.registration._result import RegistrationSettings

#: A check view with fewer points near the model than this keeps the global clamping.
MIN_VIEW_POINTS = 500

#: Bounds of :func:`local_prior_sigma`, mm: below, single-view noise; above, a calibration to redo.
PRIOR_SIGMA_RANGE = (0.005, 0.3)


def local_prior_sigma(view_spread: float) -> float:
    """The prior's σ (mm) for :func:`register_locally` from the merged registration's view spread.

    The merged views disagree (:attr:`RegistrationResult.view_spread`, mm) by about the
    calibration's error between poses, which is what a check view is there to measure: a good
    calibration (µm spread) lets the views move the clamping by little, so single-view noise in
    the weakly measured directions stays out; clipped to :data:`PRIOR_SIGMA_RANGE`. In
    ``bench/blade.py`` (80 planned poses) this takes the path error with ideal calibration data from
    0.014 to 0.0016 mm and with the seed's noise from 0.026 to 0.025 mm (against 0.1 mm fixed).
    """
    if not np.isfinite(view_spread) or view_spread < 0:
        raise ValueError(f"view_spread: must be a finite length ≥ 0 mm, got {view_spread}")
    return float(np.clip(view_spread, *PRIOR_SIGMA_RANGE))


@dataclass(frozen=True, eq=False)
class LocalClampings:
    """Clampings seen at K check poses, each refined from the global registration.

    Attributes
    ----------
    T_E_W : (K, 4, 4) mm, the clamping as the calibrated model sees it at each pose (the global
        one where the view was not accepted).
    T_E_W_global : (4, 4) mm, the merged registration they were refined from.
    shift : (K,) mm, RMS distance over the model's surface between the local and global placement.
    covariance : (K, 6, 6), posterior covariance of each view's twist (translation mm, rotation
        rad, in {W}) — data and prior together.
    n_points : (K,) scan points of each view near the model (within the trim distance).
    inlier_rmse : (K,) mm, RMS point-to-surface residual of each view's inliers.
    fitness : (K,) fraction of each view's points near the model (within the trim distance) that
        lie within the inlier distance of its surface.
    accepted : (K,) bool, whether the view's refinement is used.
    messages : (K,) what happened at each view, in words.
    prior_sigma : mm, the prior's σ in translation (rotation: ``prior_sigma / size`` rad).
    """

    T_E_W: FloatArray
    T_E_W_global: FloatArray
    shift: FloatArray
    covariance: FloatArray
    n_points: np.ndarray
    inlier_rmse: FloatArray
    fitness: FloatArray
    accepted: np.ndarray
    messages: tuple[str, ...]
    prior_sigma: float

    def __len__(self) -> int:
        return len(self.T_E_W)


def register_locally(
    model: RegistrationModel,
    cell: CellModel,
    points_S: FloatArray,
    pose_index: np.ndarray,
    q: FloatArray,
    T_E_W: FloatArray,
    *,
    prior_sigma: float,
    settings: RegistrationSettings | None = None,
    max_points: int = 20_000,
) -> LocalClampings:
    """Refine the global clamping ``T_E_W`` (4, 4) mm with each check view on its own.

    Parameters
    ----------
    model : the CAD model (:func:`prepare_model`).
    cell : the calibrated cell model that maps each view {S} → {E} at its pose.
    points_S : (M, 3) mm in {S}, the check views' clouds; ``pose_index`` (M,) int in ``[0, K)``;
        ``q`` (K, n) rad, the joint readings of the K check poses (as :func:`scan_to_flange`).
    T_E_W : (4, 4) mm, the accepted merged registration of the blade scan (the prior's mean).
    prior_sigma : mm, how far the calibration's error may move the clamping between poses (one σ
        in translation; ``prior_sigma / model.size`` rad in rotation) — about the calibration's
        error at the work; :func:`local_prior_sigma` gives it from the merged registration.
    settings : :class:`RegistrationSettings` (its trim distance, Tukey kernel and fitness limit).
    max_points : at most this many points of a view enter its fit (evenly strided).

    Raises
    ------
    ValueError
        On shapes, a non-positive ``prior_sigma`` or ``max_points`` below 100.
    """
    if not prior_sigma > 0:
        raise ValueError(f"prior_sigma: must be positive (mm), got {prior_sigma}")
    if max_points < 100:
        raise ValueError(f"max_points: need at least 100, got {max_points}")
    s = settings if settings is not None else RegistrationSettings()
    T_E_W = as_transform(T_E_W, "T_E_W")
    q = as_batch(q, (cell.robot.n_joints,), "q")
    P = scan_to_flange(cell, as_array(points_S, (None, 3), "points_S"), pose_index, q)
    views = np.asarray(pose_index)
    sigma_r = prior_sigma / model.size
    precision = np.diag([prior_sigma**-2] * 3 + [sigma_r**-2] * 3)
    T_W_E = invert(T_E_W)
    surface = np.asarray(model.coarse.points())[:, :3]
    K = len(q)
    out_T = np.broadcast_to(T_E_W, (K, 4, 4)).copy()
    shift, rmse, fit = np.zeros(K), np.full(K, np.nan), np.zeros(K)
    cov = np.broadcast_to(np.linalg.inv(precision), (K, 6, 6)).copy()
    n_pts, ok = np.zeros(K, dtype=np.int64), np.zeros(K, dtype=bool)
    messages = []
    for k in range(K):
        view = P[views == k]
        sample = view[:: max(1, len(view) // max_points)]
        # Clutter far from the blade (the belt) makes exact closest-point queries slow: drop it
        # first with the model grid's k-d tree.
        near = _nearest(model.medium_tree, transform_points(T_W_E, sample), s.num_threads)
        sample = sample[near < s.trim_distance + model.medium_voxel]
        if len(sample) < MIN_VIEW_POINTS:
            messages.append(
                f"view {k}: {len(sample)} points, fewer than {MIN_VIEW_POINTS}; global clamping kept"
            )
            continue
        local = _fine(model, sample, T_W_E, s, s.max_iterations, precision)
        T, H, r, keep = local.T, local.H, local.r, local.keep
        n_pts[k] = int(keep.sum())
        inlier = np.abs(r) < s.inlier_distance
        # Of the points near the model: with the prior this close, the rest is clutter (the belt,
        # the fixture), which a check view next to the belt sees plenty of.
        fitness = fit[k] = float(inlier.sum() / max(n_pts[k], 1))
        rmse[k] = float(np.sqrt(np.mean(r[inlier] ** 2))) if inlier.any() else float("inf")
        if n_pts[k] < MIN_VIEW_POINTS or fitness < s.min_fitness:
            messages.append(
                f"view {k}: fitness {fitness:.3f} of {n_pts[k]} points near the model (need "
                f"{s.min_fitness} and {MIN_VIEW_POINTS}); global clamping kept"
            )
            continue
        out_T[k] = invert(T)
        cov[k] = np.linalg.inv(H)
        moved = transform_points(T, transform_points(T_E_W, surface)) - surface
        shift[k] = float(np.sqrt(np.mean(np.sum(moved**2, axis=1))))
        ok[k] = True
        messages.append(f"view {k}: refined by {1e3 * shift[k]:.1f} µm RMS, fitness {fitness:.3f}")
    return LocalClampings(
        T_E_W=out_T,
        T_E_W_global=T_E_W,
        shift=shift,
        covariance=cov,
        n_points=n_pts,
        inlier_rmse=rmse,
        fitness=fit,
        accepted=ok,
        messages=tuple(messages),
        prior_sigma=prior_sigma,
    )
