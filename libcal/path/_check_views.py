"""Check views: scans of the clamped blade at postures next to the grinding path, and their use.

The merged registration gives one clamping for the whole path; the calibrated model's error
differs from pose to pose, so one clamping leaves each waypoint with the difference between the
model's error at the scan poses and at its own posture (0.1 mm RMS on the seed's noise with 80
planned poses). A check view is a scan taken with the blade backed off the belt along its normal
at a waypoint's posture; the clamping refined from it (:func:`libcal.registration.register_locally`)
carries the model's error at that posture, and the waypoints around it use it (interpolated
between the views of a strip), so eq. (1) sees the same error on both sides and it cancels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_transform
from libcal.blade import GrindingPath
from libcal.frames import make_transform, matrix_to_rotvec, rotvec_to_matrix
from libcal.kinematics import RobotModel
from libcal.path._joints import plan_joint_path


@dataclass(frozen=True)
class CheckViews:
    """Postures to scan the clamped blade at, next to the grinding path.

    Attributes
    ----------
    q : (K, n) rad, joint targets of the check views, in path order.
    waypoint : (K,) int, the waypoint whose posture each view takes (backed off the belt).
    retract : mm, how far the blade is backed off the belt along the belt's normal.
    """

    q: FloatArray
    waypoint: np.ndarray
    retract: float

    def __len__(self) -> int:
        return len(self.q)


def plan_check_views(
    robot: RobotModel,
    path: GrindingPath,
    T_E_W: FloatArray,
    T_T_B: FloatArray,
    *,
    per_strip: int = 3,
    retract: float = 50.0,
    nominal: RobotModel | None = None,
) -> CheckViews:
    """``per_strip`` check views per strip of ``path``, at its waypoints' postures backed off by ``retract``.

    The views sit at the centres of ``per_strip`` equal parts of each strip; a view whose backed-off
    posture cannot be executed moves to the nearest waypoint of its strip whose posture can.

    Parameters
    ----------
    robot : the calibrated robot model (the views' joint targets are solved on it).
    path : the grinding path in {W}.
    T_E_W : (4, 4) mm, the blade's merged registration; T_T_B : (4, 4) mm, the base in the tool
        frame, as for :func:`plan_joint_path`.
    per_strip : views per strip (≥ 1); 3 leave 0.02–0.04 mm on the seed's cell, 1 about 0.04.
    retract : mm (≥ 0) off the belt along its normal, clear of the belt while the scan is taken.
    nominal : the closed-form seed model, as for :func:`plan_joint_path`.

    Raises
    ------
    ValueError
        On a bad ``per_strip`` or ``retract``, or a strip without any executable backed-off posture.
    """
    if per_strip < 1:
        raise ValueError(f"per_strip: need at least 1 view per strip, got {per_strip}")
    if not retract >= 0:
        raise ValueError(f"retract: must be ≥ 0 mm, got {retract}")
    T_T_B = as_transform(T_T_B, "T_T_B")
    # Backing the blade off by ``retract`` along z_T = moving the tool frame out by as much.
    backed_off = make_transform(np.eye(3), np.array([0.0, 0.0, -retract])) @ T_T_B
    plan = plan_joint_path(robot, path, T_E_W, backed_off, nominal=nominal)
    picks: list[int] = []
    for strip in np.unique(path.strip):
        members = np.flatnonzero(path.strip == strip)
        usable = members[plan.ok[members]]
        if not len(usable):
            raise ValueError(
                f"path: no waypoint of strip {int(strip)} can be reached {retract} mm off the belt"
            )
        centres = members[((np.arange(per_strip) + 0.5) / per_strip * len(members)).astype(int)]
        chosen = usable[np.abs(usable[None, :] - centres[:, None]).argmin(axis=1)]
        picks.extend(int(i) for i in np.unique(chosen))
    idx = np.array(picks, dtype=np.int64)
    return CheckViews(q=np.asarray(plan.q[idx]), waypoint=idx, retract=float(retract))


def waypoint_clampings(
    path: GrindingPath, views: CheckViews, T_E_W: FloatArray, usable: np.ndarray
) -> FloatArray:
    """One clamping per waypoint ``(N, 4, 4)`` mm from the check views' clampings ``T_E_W`` (K, 4, 4).

    Between two usable views of a strip the clamping is interpolated linearly in the waypoint
    index (rotation vector and translation of the small difference); before the first and after
    the last it is held. A strip without a usable view (``usable`` (K,) bool False) gets the
    clamping of the nearest usable view along the path. Input for :func:`plan_joint_path`.

    Raises
    ------
    ValueError
        On shapes, or no usable view at all.
    """
    T_E_W = np.asarray(T_E_W, dtype=np.float64)
    usable = np.asarray(usable, dtype=bool)
    if T_E_W.shape != (len(views), 4, 4) or usable.shape != (len(views),):
        raise ValueError(
            f"T_E_W, usable: expected ({len(views)}, 4, 4) and ({len(views)},), "
            f"got {T_E_W.shape}, {usable.shape}"
        )
    if not usable.any():
        raise ValueError("usable: no check view is usable")
    good = np.flatnonzero(usable)
    at = views.waypoint[good]
    out = np.empty((len(path), 4, 4))
    for strip in np.unique(path.strip):
        members = np.flatnonzero(path.strip == strip)
        mine = good[path.strip[at] == strip]
        if not len(mine):
            nearest = good[np.abs(at - members.mean()).argmin()]
            out[members] = T_E_W[nearest]
            continue
        pos = views.waypoint[mine]
        for i in members:
            k = int(np.searchsorted(pos, i))
            if k == 0 or k == len(pos):
                out[i] = T_E_W[mine[min(k, len(pos) - 1)]]
                continue
            a, b = mine[k - 1], mine[k]
            t = (i - pos[k - 1]) / (pos[k] - pos[k - 1])
            D = T_E_W[b] @ np.linalg.inv(T_E_W[a])
            step = make_transform(rotvec_to_matrix(t * matrix_to_rotvec(D[:3, :3])), t * D[:3, 3])
            out[i] = step @ T_E_W[a]
    return out
