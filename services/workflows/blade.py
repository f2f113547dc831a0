"""Blades, their scans and their grinding paths, as the ``grindcell`` command and the path transformer
share them: built-in blades by kind, a simulated scan of the clamped blade, the registration
figures, and the joint targets of a path on a calibrated cell (seed eq. 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np

from libcal import CellModel
from libcal._validation import FloatArray
from libcal.blade import AVIATION_SPEC, NUCLEAR_SPEC, Blade, BladeSpec, GrindingPath, make_blade
from libcal.path import (
    CheckViews,
    JointPath,
    RobotProgram,
    default_belt_frame,
    grinding_program,
    plan_check_views,
    plan_joint_path,
    tool_in_base,
    waypoint_clampings,
)
from libcal.registration import (
    LocalClampings,
    RegistrationModel,
    RegistrationResult,
    RegistrationSettings,
    register_locally,
)
from schemas.path_transform import RegistrationFigures

BladeKind = Literal["nuclear", "aviation"]

#: The built-in blades by kind: the 900 mm nuclear and the 320 mm aviation blade of the seed's Fig. 1.
BLADE_KINDS: Final[dict[str, BladeSpec]] = {"nuclear": NUCLEAR_SPEC, "aviation": AVIATION_SPEC}

#: A scan point this close to the CAD surface is an inlier, mm (as the path transformer's default):
#: views mapped with a sphere-based calibration and a 0.11 mm-repeatable robot disagree by
#: 0.1–0.4 mm in the simulated cell, which libcal's 0.1 mm band counts as misfit.
INLIER_DISTANCE: Final = 0.3


def kind_blade(kind: BladeKind, *, n_span: int = 120, n_chord: int = 60) -> Blade:
    """The built-in blade ``kind`` meshed with ``n_span`` sections of ``2·n_chord`` points, in {W} (mm).

    The defaults are the cell's (``GRINDCELL_BLADE_N_SPAN`` / ``_N_CHORD``), so the mesh is the one
    the scanner adapter scans and the path transformer registers against.
    """
    return make_blade(BLADE_KINDS[kind], n_span=n_span, n_chord=n_chord)


def belt_frame(T_T_S: FloatArray | None) -> FloatArray:
    """The belt frame ``T_T_S`` (4, 4) mm: the one given, or the simulated cell's
    (:func:`libcal.path.default_belt_frame`)."""
    return default_belt_frame() if T_T_S is None else np.asarray(T_T_S, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class CheckedClamping:
    """Check views of a path and the clampings refined from their scans (``local`` per view)."""

    views: CheckViews
    local: LocalClampings


def plan_blade_path(
    calibrated: CellModel,
    nominal: CellModel,
    path: GrindingPath,
    T_E_W: FloatArray,
    T_T_S: FloatArray | None = None,
    checked: CheckedClamping | None = None,
) -> JointPath:
    """Joint targets of ``path`` for the blade clamped at ``T_E_W`` (4, 4) mm on the calibrated cell.

    Seed eq. (1): the belt ``T_T_S`` (4, 4) mm, fixed in the world {S} (default: the simulated
    cell's, :func:`libcal.path.default_belt_frame`), is put in the calibrated {B} with the
    calibrated ``T_S_B``; the closed form of ``nominal``'s robot seeds the inverse kinematics on
    ``calibrated``'s. With ``checked``, each waypoint uses the clamping of the check views around it
    (:func:`libcal.path.waypoint_clampings`) instead of ``T_E_W``. Every waypoint the robot cannot
    execute is a problem of the result.
    """
    T_T_B = tool_in_base(belt_frame(T_T_S), calibrated)
    clamping = (
        T_E_W
        if checked is None
        else waypoint_clampings(path, checked.views, checked.local.T_E_W, checked.local.accepted)
    )
    return plan_joint_path(calibrated.robot, path, clamping, T_T_B, nominal=nominal.robot)


def blade_program(
    calibrated: CellModel,
    nominal: CellModel,
    path: GrindingPath,
    plan: JointPath,
    T_E_W: FloatArray,
    T_T_S: FloatArray | None = None,
    *,
    clearance: float = 30.0,
    air_speed: float = 200.0,
    header: tuple[tuple[str, str], ...] = (),
) -> RobotProgram:
    """The robot program of a feasible ``plan`` (:func:`plan_blade_path`) for the controller running
    ``nominal``'s robot: approach and retract ``clearance`` mm above the belt, the strips joined
    above it at ``air_speed`` mm/s, the belt (``T_T_S`` as for :func:`plan_blade_path`, put in the
    calibrated {B}) as the stationary tool and the blade clamped at ``T_E_W`` (4, 4) mm as the
    robot-held work object (:func:`libcal.path.grinding_program`; raises ValueError as it does).
    """
    T_T_B = tool_in_base(belt_frame(T_T_S), calibrated)
    return grinding_program(
        calibrated.robot, nominal.robot, path, plan, T_E_W, T_T_B,
        clearance=clearance, air_speed=air_speed, header=header,
    )  # fmt: skip


def blade_check_views(
    calibrated: CellModel,
    nominal: CellModel,
    path: GrindingPath,
    T_E_W: FloatArray,
    T_T_S: FloatArray | None = None,
    *,
    per_strip: int = 3,
    retract: float = 50.0,
) -> CheckViews:
    """Check views of ``path`` (:func:`libcal.path.plan_check_views`) for the blade registered at ``T_E_W``.

    The belt as for :func:`plan_blade_path`; ``per_strip`` views per strip, the blade backed off
    the belt by ``retract`` mm. Raises ValueError as :func:`~libcal.path.plan_check_views`.
    """
    T_T_B = tool_in_base(belt_frame(T_T_S), calibrated)
    return plan_check_views(
        calibrated.robot, path, T_E_W, T_T_B, per_strip=per_strip, retract=retract, nominal=nominal.robot
    )


#: A check scan's joint readings this far (rad, any joint) from its view's target were not taken there.
CHECK_VIEW_Q_TOLERANCE: Final = 1e-3


def check_clampings(
    model: RegistrationModel,
    calibrated: CellModel,
    views: CheckViews,
    points_S: FloatArray,
    pose_index: np.ndarray,
    q: FloatArray,
    T_E_W: FloatArray,
    *,
    prior_sigma: float,
    settings: RegistrationSettings | None = None,
) -> CheckedClamping:
    """The clampings seen at the check ``views`` from their scan, for :func:`plan_blade_path`.

    ``points_S`` (M, 3) mm in {S}, ``pose_index`` (M,) and ``q`` (K, n) rad are the scan taken at
    the K views (:func:`libcal.registration.register_locally` on the ``calibrated`` cell, the
    merged registration ``T_E_W`` (4, 4) mm as the prior with ``prior_sigma`` mm, e.g.
    :func:`libcal.registration.local_prior_sigma` of its view spread).

    Raises
    ------
    ValueError
        ``q`` not one reading per view within :data:`CHECK_VIEW_Q_TOLERANCE` of its target (the
        message starts with ``q:``), or as :func:`~libcal.registration.register_locally`.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape != views.q.shape:
        raise ValueError(
            f"q: {q.shape[0]} poses of {q.shape[1] if q.ndim == 2 else '?'} joints; "
            f"the check views are {len(views)} of {views.q.shape[1]}"
        )
    off = np.abs(q - views.q)
    if off.max() > CHECK_VIEW_Q_TOLERANCE:
        k, j = np.unravel_index(int(off.argmax()), off.shape)
        raise ValueError(
            f"q: pose {k} is {off[k, j]:.4g} rad off check view {k} at joint {j + 1} (tolerance "
            f"{CHECK_VIEW_Q_TOLERANCE:g}); the scan was not taken at these check views"
        )
    local = register_locally(
        model, calibrated, points_S, pose_index, q, T_E_W, prior_sigma=prior_sigma, settings=settings
    )
    return CheckedClamping(views, local)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def registration_figures(res: RegistrationResult) -> RegistrationFigures:
    """The contract form of a registration result (non-finite figures become null)."""
    cov = np.asarray(res.covariance)
    return RegistrationFigures(
        T_E_W=np.asarray(res.T_E_W).tolist(),
        accepted=res.accepted,
        message=res.message,
        fitness=res.fitness,
        inlier_rmse=_finite(res.inlier_rmse),
        overlap=res.overlap,
        condition_number=_finite(res.condition_number),
        covariance=cov.tolist() if np.all(np.isfinite(cov)) else None,
        candidate_scores=tuple(float(s) for s in res.candidate_scores),
        n_points=res.n_points,
        iterations=res.iterations,
        timings=dict(res.timings),
        view_offsets=tuple(_finite(float(v)) for v in res.view_offsets),
    )
