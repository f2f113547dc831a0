"""Calibration pose planning: observable, visible, collision-free poses in a short tour."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_batch
from libcal.cell import CellModel
from libcal.identification import (
    analyse_identifiability,
    parameter_groups,
    predict_precision,
    preference_order,
)
from libcal.kinematics import sphere_centre_jacobian
from libcal.planning._candidates import physical_poses
from libcal.planning._collision import Box, in_collision
from libcal.planning._design import Criterion, criterion_value, select_design, travel_order
from libcal.volume import MeasurementVolume


@dataclass(frozen=True)
class PosePlan:
    """Planned calibration poses and the accuracy they are predicted to give.

    Attributes
    ----------
    q : (n, n_joints) joint targets in visiting order, rad.
    criterion : ``"i"`` (mean prediction variance) or ``"d"`` (determinant).
    criterion_value : the criterion at the plan (I: mm² per unit σ²; D: log det).
    predicted_rms : held-out centre RMS predicted before moving, mm, at ``sigma``.
    sigma : per-axis noise of a sphere centre assumed for the prediction, mm.
    identified : parameter names the plan is designed to identify.
    predicted_std : (k,) σ of each ``identified`` parameter predicted at ``sigma`` from the Fisher
        information of the planned poses (:func:`~libcal.identification.predict_precision`), mm
        for lengths, rad for angles.
    n_candidates : reachable, visible, collision-free candidates the plan was chosen from.
    travel : sum over the tour of the largest joint move between consecutive poses, rad.
    """

    q: FloatArray
    criterion: str
    criterion_value: float
    predicted_rms: float
    sigma: float
    identified: tuple[str, ...]
    n_candidates: int
    travel: float
    predicted_std: FloatArray


def _scaled_blocks(
    cell: CellModel, q: FloatArray, cols: np.ndarray, scale: FloatArray, points_E: FloatArray | None = None
) -> FloatArray:
    _, J = sphere_centre_jacobian(cell.robot, q, cell.T_S_B, cell.c_E if points_E is None else points_E)
    return np.asarray(J[:, :, cols] / scale)


def predicted_holdout_rms(
    cell: CellModel,
    q_fit: FloatArray,
    q_eval: FloatArray,
    sigma: float,
    cols: np.ndarray,
    points_E: FloatArray | None = None,
) -> float:
    """Held-out RMS (mm) of a flange point predicted from the covariance at ``q_fit`` ``(N, n)`` rad.

    ``sqrt(mean_k trace(J_k (JᵀJ)⁻¹ J_kᵀ)) · σ`` over the poses ``q_eval`` ``(K, n)`` with the
    parameters ``cols`` estimated and noise ``sigma`` mm per axis — what the efficient estimator
    attains — for the sphere centre, or for ``points_E`` ``(K, 3)`` mm in {E} (one per pose).
    """
    _, J = sphere_centre_jacobian(cell.robot, q_fit, cell.T_S_B, cell.c_E)
    _, Je = sphere_centre_jacobian(cell.robot, q_eval, cell.T_S_B, cell.c_E if points_E is None else points_E)
    A = J[:, :, cols].reshape(-1, len(cols))
    info_inv = np.linalg.inv(A.T @ A)
    Jk = Je[:, :, cols]
    return float(np.sqrt(np.mean(np.einsum("nij,jk,nik->n", Jk, info_inv, Jk))) * sigma)


#: Equations a plan must give beyond its parameters (each pose gives 3: a sphere centre).
POSE_MARGIN = 10
#: The parameters identifiable for a 6R robot from sphere-centre positions at most: 4 per
#: revolute joint and 6 of the base, less the 3 a point measurement cannot see (4R + 6 − 3, the
#: position-only count of Everett & Hollerbach); the paper cell identifies all 27 (a test checks).
PARAMETERS_6R = 27


def min_poses(n_parameters: int) -> int:
    """The fewest poses :func:`plan_poses` plans for ``n_parameters`` identifiable parameters:
    ``3 · n ≥ n_parameters + POSE_MARGIN``."""
    return -(-(n_parameters + POSE_MARGIN) // 3)


#: The fewest poses a plan for a 6R robot takes (13): what a request for one must ask at least.
MIN_POSES_6R = min_poses(PARAMETERS_6R)


def plan_poses(
    nominal: CellModel,
    volume: MeasurementVolume,
    n_poses: int,
    rng: np.random.Generator,
    *,
    obstacles: Sequence[Box] = (),
    n_candidates: int = 1500,
    criterion: Criterion = "i",
    sigma: float = 0.034,
    sphere_radius: float = 30.0,
    stem_cone_deg: float = 60.0,
    link_radius: float = 120.0,
    q_workspace: FloatArray | None = None,
    workspace_points_E: FloatArray | None = None,
) -> PosePlan:
    """Plan ``n_poses`` calibration poses that make the identifiable parameters most observable.

    1. Candidates: :func:`physical_poses` (sphere inside the measurement volume, stem behind it,
       inside the joint limits), minus those whose skeleton hits an ``obstacles`` box.
    2. The identifiable parameters at the candidates (:func:`analyse_identifiability`).
    3. Greedy selection plus Fedorov exchange (:func:`select_design`) on column-scaled Jacobian
       blocks: ``"i"`` minimises the mean prediction variance over all candidates — the held-out
       figure itself — and ``"d"`` maximises the information determinant (D-optimal).
    4. A short tour through the chosen poses (:func:`travel_order`).

    Parameters
    ----------
    nominal : CellModel with the robot controller's model and the best known ``T_S_B``, ``c_E``.
    volume : the scanner's measurement volume in {S}.
    n_poses : poses to plan (≥ :data:`MIN_POSES_6R` = 13 for the 27 parameters of a 6R robot).
    rng : draws the candidates.
    sigma : per-axis noise of a centre (scanner and robot together), mm, for ``predicted_rms``.
    q_workspace : (K, n) rad, the poses where accuracy matters (e.g. a grinding path's joint
        targets); the I-criterion and ``predicted_rms`` then average over them instead of over
        the candidates, so the plan informs the directions the work will use.
    workspace_points_E : (K, 3) mm in {E}, with ``q_workspace``: the point whose accuracy matters
        at each of those poses (e.g. a waypoint's contact point on the clamped blade, often far
        further out than the sphere, so flange orientation weighs more); default the sphere centre.

    Raises
    ------
    ValueError
        Too few poses for the identifiable parameters, or too few collision-free candidates.
    """
    q_all = physical_poses(
        nominal, volume, n_candidates, rng, sphere_radius=sphere_radius, stem_cone_deg=stem_cone_deg
    )
    if obstacles:
        q_all = q_all[~in_collision(nominal, q_all, obstacles, link_radius)]
    _, J = sphere_centre_jacobian(nominal.robot, q_all, nominal.T_S_B, nominal.c_E)
    names = nominal.parameter_names()
    ident = analyse_identifiability(
        J.reshape(-1, J.shape[2]), names, parameter_groups(nominal), preference=preference_order(nominal)
    )
    cols = ident.identified
    if n_poses < min_poses(len(cols)):
        raise ValueError(
            f"n_poses: {n_poses} poses cannot identify {len(cols)} parameters with margin; "
            f"plan at least {min_poses(len(cols))}"
        )
    if len(q_all) < 2 * n_poses:
        raise ValueError(
            f"obstacles: only {len(q_all)} collision-free candidates for {n_poses} poses; "
            "raise n_candidates or check the obstacle boxes"
        )
    scale = np.linalg.norm(J[:, :, cols].reshape(-1, len(cols)), axis=0)
    Jc = _scaled_blocks(nominal, q_all, cols, scale)
    q_eval = q_all if q_workspace is None else as_batch(q_workspace, (nominal.robot.n_joints,), "q_workspace")
    p_eval = None if workspace_points_E is None else as_batch(workspace_points_E, (3,), "workspace_points_E")
    Jw = Jc if q_workspace is None else _scaled_blocks(nominal, q_eval, cols, scale, p_eval)
    S = np.einsum("kij,kil->jl", Jw, Jw) / len(Jw)  # mean outer product over the workspace
    chosen = select_design(Jc, n_poses, S, criterion)
    q_plan = q_all[chosen]
    order = travel_order(q_plan)
    q_plan = q_plan[order]
    M = np.einsum("kij,kil->jl", Jc[chosen], Jc[chosen])
    travel = float(np.abs(np.diff(q_plan, axis=0)).max(axis=1).sum())
    identified = tuple(names[i] for i in cols)
    return PosePlan(
        q=q_plan,
        criterion=criterion,
        criterion_value=criterion_value(M, S, criterion),
        predicted_rms=predicted_holdout_rms(nominal, q_plan, q_eval, sigma, cols, p_eval),
        sigma=sigma,
        identified=identified,
        n_candidates=len(q_all),
        travel=travel,
        predicted_std=predict_precision(nominal, q_plan, sigma, identified=identified).std,
    )
