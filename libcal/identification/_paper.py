"""The seed paper's method: one linearised least-squares step from pairs of scans (eq. 14–26)."""

from __future__ import annotations

import numpy as np

from libcal._threads import one_blas_thread
from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.frames import invert, make_transform, nearest_rotation, skew, transform_points
from libcal.identification._choice import parameter_groups, preference_order
from libcal.identification._data import Observations
from libcal.identification._identifiability import FixedParameter, analyse_identifiability
from libcal.identification._initial import PAIRS_TOO_ALIKE, initial_scanner_pose, mean_centre_in_flange
from libcal.identification._result import CalibrationResult, one_step_result
from libcal.kinematics import flange_twist_jacobian, link_frames
from libcal.parameters import POSE_PARAMETER_NAMES, SPHERE_PARAMETER_NAMES

#: The refusal when the dataset gives no pairs and consecutive poses are too alike in orientation.
CONSECUTIVE_TOO_ALIKE = (
    "poses: too little orientation variety — the paper's method pairs consecutive poses when the "
    "dataset gives no pairs, and eq. (23) needs the two poses of a pair to differ in flange "
    "orientation (with equal orientation the scanner position cancels out); record poses whose "
    "orientations differ by tens of degrees, or give pairs that do"
)


def scanner_twist_jacobian(frames: FloatArray, T_S_B: FloatArray) -> FloatArray:
    """``G_j`` of eq. (13): the flange's differential motion ``^S D`` per unit of Δq, ``(N, 6, 4n+6)``.

    Δq = [Δa, Δα, Δd, Δθ, D_B] with ``D_B`` = (d_B, δ_B) applied in {B} as in eq. (9). A spatial
    twist (d, δ) in {B} becomes ``(R d + t × Rδ, Rδ)`` in {S} for ``T_S_B = [R t]``.
    """
    G_dh = flange_twist_jacobian(frames)
    N = G_dh.shape[0]
    G_B = np.concatenate([G_dh, np.broadcast_to(np.eye(6), (N, 6, 6))], axis=2)
    R, t = T_S_B[:3, :3], T_S_B[:3, 3]
    to_S = np.zeros((6, 6))
    to_S[:3, :3] = R
    to_S[:3, 3:] = skew(t) @ R
    to_S[3:, 3:] = R
    return np.asarray(np.einsum("ij,njk->nik", to_S, G_B), dtype=np.float64)


@one_blas_thread
def calibrate_paper(obs: Observations, prior: CellModel) -> CalibrationResult:
    """The seed paper's calibration, faithfully: eq. (21–26), then (14–18) once, then (19–20).

    1. ``T_S_B`` initial value from the pairs by eq. (21–26) (rotation projected by SVD).
    2. For each scan ``K_j = R_S_Eᵀ [−I  S(^S p_j)] G_j`` (eq. 14–15); pairs give
       ``(K_1 − K_2) Δq = ^E p_2 − ^E p_1`` (eq. 16–17), stacked into ``A Δq = B`` (eq. 18).
    3. ``Δq = (AᵀA)⁻¹AᵀB``. AᵀA is singular for sphere centres (7 of the 30+3 directions are not
       observable; see :func:`calibrate_identified`), so its inverse does not exist; the
       Moore–Penrose solution used here is the paper's formula wherever that formula is defined and
       its minimum-norm continuation where it is not.
    4. Compensation: DH += Δq[:24]; ``T_S_B += T_S_B·Δ_B`` (eq. 19), whose rotation block is then
       projected back onto SO(3) (a second-order change); ``c_E`` = mean compensated centre in {E}
       (eq. 4), as the paper reports it in Table III.

    The appendix code builds Δ_B from ``dq(25:27)`` as rotation and ``dq(28:30)`` as translation,
    against eq. (19) and the definition of D_B (translation first); the equations are followed.

    Parameters
    ----------
    obs : Observations with ``pairs`` (or consecutive pairs), centres in {S} mm, q rad.
    prior : CellModel — its robot is the nominal model the controller uses; its T_S_B and c_E are
        not used (the method computes its own initial value).
    """
    pairs = obs.pair_indices()
    n = prior.robot.n_joints
    n_par = 4 * n + 6
    if 3 * len(pairs) < n_par or len(pairs) < 4:
        raise ValueError(
            f"pairs: the paper's method needs at least {n_par // 3} pairs of scans "
            f"(3 equations a pair for {n_par} unknowns), got {len(pairs)}"
        )
    frames = link_frames(prior.robot, obs.q)
    T_B_E = frames[:, -1]
    refusal = PAIRS_TOO_ALIKE if obs.pairs is not None else CONSECUTIVE_TOO_ALIKE
    T_S_B0, _ = initial_scanner_pose(T_B_E, obs.centres_S, pairs, refusal=refusal)
    T_S_E = T_S_B0 @ T_B_E
    p_E = transform_points(invert(T_S_E), obs.centres_S)
    G = scanner_twist_jacobian(frames, T_S_B0)
    minus_I_S = np.concatenate([np.broadcast_to(-np.eye(3), (obs.n, 3, 3)), skew(obs.centres_S)], axis=2)
    K = np.swapaxes(T_S_E[:, :3, :3], 1, 2) @ minus_I_S @ G
    i, j = pairs[:, 0], pairs[:, 1]
    A = (K[i] - K[j]).reshape(-1, n_par)
    B = (p_E[j] - p_E[i]).reshape(-1)
    dq = np.linalg.lstsq(A, B, rcond=None)[0]

    D_B = dq[4 * n :]
    delta_B = np.zeros((4, 4))
    delta_B[:3, :3] = skew(D_B[3:])
    delta_B[:3, 3] = D_B[:3]
    T_cps = T_S_B0 + T_S_B0 @ delta_B
    T_S_B = make_transform(nearest_rotation(T_cps[:3, :3]), T_cps[:3, 3])
    robot = prior.robot.with_errors(dq[: 4 * n])
    c_E = mean_centre_in_flange(T_S_B @ link_frames(robot, obs.q)[:, -1], obs.centres_S)
    model = CellModel(robot, T_S_B, c_E)
    names = prior.parameter_names()
    groups = parameter_groups(prior)
    # The paper's Δq has no tilts: its columns are the 4n DH names and the 6 of D_B.
    params = prior.parameters
    paper_names = [*prior.robot.dh_parameter_names(), *POSE_PARAMETER_NAMES]
    paper_cols = params.indices(paper_names).tolist()
    position = {col: j for j, col in enumerate(paper_cols)}
    # Which of the 4n + 6 columns the pairs determine, pivoted as for identified; the rest
    # carry the pseudo-inverse's minimum-norm value, which is a choice, not an estimate.
    ident = analyse_identifiability(
        A, paper_names, groups, preference=[position[i] for i in preference_order(prior) if i in position]
    )
    kept = [paper_names[i] for i in ident.identified]
    no_tilt = tuple(
        FixedParameter(nm, "held at the prior: the paper's model has no tilt β (modified DH only)")
        for nm in names[params.group("dh")]
        if nm not in paper_names
    )
    minimum_norm = tuple(
        FixedParameter(f.name, f"minimum-norm value (AᵀA singular; not an estimate): {f.reason}")
        for f in ident.fixed
    )
    Ak = A[:, ident.identified]
    sv_kept = np.linalg.svd(Ak / np.linalg.norm(Ak, axis=0), compute_uv=False)
    return one_step_result(
        "paper",
        prior,
        model,
        obs,
        identified=(*kept, *SPHERE_PARAMETER_NAMES),
        fixed=(*minimum_norm, *no_tilt),
        rank=ident.rank,
        condition_number=float(sv_kept[0] / sv_kept[-1]),
        message=(
            f"one linearised step over {n_par} parameters from {len(pairs)} pairs; the column-scaled "
            f"A of eq. (18) has rank {ident.rank} of {n_par}: those are determined, the other "
            f"{len(minimum_norm)} ({', '.join(f.name for f in minimum_norm)}) take the pseudo-inverse's "
            "minimum-norm value; c_E from the mean compensated centre; the method gives no uncertainty"
        ),
    )
