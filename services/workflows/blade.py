"""The blade workflow, as the ``grindcell`` commands and the path transformer share it: register a
scan (:func:`register_blade`), refine the clamping at check views (:func:`refine_at_check_views`,
which checks the scan's joint readings against the views' targets), plan the path and its robot
program (:func:`plan_registered_path`), or all of it from one scan (:func:`transform_path`).

Every surface renders the same figures: :class:`~schemas.path_transform.RegistrationFigures` and
:class:`~schemas.path_transform.CheckViewFigures` (mm; a check view not accepted has a null
shift). Simulated scans are in :mod:`services.workflows.blade_simulation`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np

from libcal import CellModel, FloatArray
from libcal.blade import AVIATION_SPEC, NUCLEAR_SPEC, Blade, BladeSpec, GrindingPath, Mesh, make_blade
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
    local_prior_sigma,
    prepare_model,
    register_locally,
    register_points,
    register_scan,
)
from schemas.blade import ScanFrame
from schemas.path_transform import CheckViewFigures, RegistrationFigures

BladeKind = Literal["nuclear", "aviation"]

#: The built-in blades by kind: the 900 mm nuclear and the 320 mm aviation blade of the seed's Fig. 1.
BLADE_KINDS: Final[dict[str, BladeSpec]] = {"nuclear": NUCLEAR_SPEC, "aviation": AVIATION_SPEC}

#: A scan point this close to the CAD surface is an inlier, mm: libcal's one default
#: (:class:`~libcal.registration.RegistrationSettings`), which the CLI, the bus and REST all take.
INLIER_DISTANCE: Final = RegistrationSettings().inlier_distance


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


def registration_model(mesh: Mesh, spacing: float, seed: int = 0) -> RegistrationModel:
    """The CAD mesh ({W}, mm) sampled every ``spacing`` mm for registration, with
    ``default_rng(seed)``: every surface samples a mesh alike (reproducible)."""
    return prepare_model(mesh, np.random.default_rng(seed), spacing=spacing)


def registration_settings(inlier_distance: float = INLIER_DISTANCE, threads: int = 1) -> RegistrationSettings:
    """The registration knobs of every surface: libcal's defaults but the ``inlier_distance`` band (mm)
    and the fine fit's ``threads``."""
    return RegistrationSettings(inlier_distance=inlier_distance, num_threads=threads)


@dataclass(frozen=True, eq=False)
class BladeScanData:
    """A blade scan as the workflow takes it.

    Attributes
    ----------
    points_S : (M, 3) float32 mm, the clouds concatenated in pose order: in {S} (``frame``
        ``scanner-robot`` or ``fixture``) or in {E} (``flange``).
    pose_index : (M,) int64, the view (pose) of each point.
    q : (K, n) joint readings at the views, rad; (K, 0) where no robot held the part.
    source : where it came from (``scanner``, ``inline``, ``file``).
    archive : where it was saved or read from, or None.
    frame : how the points map into the part's holder (:data:`schemas.blade.ScanFrame`).
    """

    points_S: np.ndarray
    pose_index: np.ndarray
    q: FloatArray
    source: str
    archive: str | None = None
    frame: ScanFrame = "scanner-robot"


def scan_readings(
    scan: BladeScanData, calibrated: CellModel | None, robot: str = "the calibrated robot"
) -> FloatArray:
    """The joint readings ``(K, n)`` rad of a robot-held ``scan`` ({S}), checked against the
    ``calibrated`` cell's robot (named ``robot`` in the message); raises ValueError
    (``calibration:`` none given, ``q:`` not one reading of each joint per view)."""
    if calibrated is None:
        raise ValueError("calibration: a robot-held scan in {S} is mapped into {E} with one; none given")
    n = calibrated.robot.n_joints
    q = np.asarray(scan.q, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != n:
        got = q.shape[1] if q.ndim == 2 else q.shape
        raise ValueError(f"q: {got} readings per pose; {robot} has {n} joints")
    return q


def register_blade(
    model: RegistrationModel,
    calibrated: CellModel | None,
    scan: BladeScanData,
    *,
    T_E_W_prior: FloatArray | None = None,
    settings: RegistrationSettings | None = None,
) -> RegistrationResult:
    """Register ``scan`` to the CAD ``model``: the clamping ``T_E_W`` (4, 4) mm and its figures.

    A ``scanner-robot`` scan is mapped {S} → {E} with the ``calibrated`` cell at its readings
    (:func:`libcal.registration.register_scan`); a ``flange`` scan is in {E} already and a
    ``fixture`` scan is registered in {S} (``T_E_W`` is then {W} in {S}), both with
    :func:`libcal.registration.register_points` and no cell.

    Raises
    ------
    ValueError
        ``q`` not one reading of the robot's joints per pose (the message starts with ``q:``), no
        ``calibrated`` cell for a ``scanner-robot`` scan, or as libcal raises.
    """
    s = registration_settings() if settings is None else settings
    if scan.frame != "scanner-robot":
        return register_points(
            model, scan.points_S, T_E_W_prior=T_E_W_prior, settings=s, view_index=scan.pose_index
        )
    q = scan_readings(scan, calibrated)
    assert calibrated is not None  # scan_readings refuses a robot-held scan without a cell
    return register_scan(
        model, calibrated, scan.points_S, scan.pose_index, q, T_E_W_prior=T_E_W_prior, settings=s
    )


def check_view_figures(checked: CheckedClamping, scan: BladeScanData, per_strip: int) -> CheckViewFigures:
    """The contract form of check views ``checked``, scanned as ``scan``, ``per_strip`` asked for.

    Shifts in mm (RMS over the model's surface), null for a view not accepted.
    """
    local = checked.local
    accepted = np.asarray(local.accepted, dtype=bool)
    shift = np.asarray(local.shift, dtype=np.float64)
    moved = shift[accepted]
    return CheckViewFigures(
        n_views=len(local),
        n_accepted=int(accepted.sum()),
        per_strip=per_strip,
        retract=checked.views.retract,
        prior_sigma=local.prior_sigma,
        waypoints=tuple(int(i) for i in checked.views.waypoint),
        accepted=tuple(bool(a) for a in accepted),
        shift=tuple(float(x) if a else None for x, a in zip(shift, accepted, strict=True)),
        shift_median=float(np.median(moved)) if len(moved) else None,
        shift_max=float(moved.max()) if len(moved) else None,
        n_points=len(scan.points_S),
        archive=scan.archive,
        messages=tuple(m for m, ok in zip(local.messages, accepted, strict=True) if not ok),
    )


@dataclass(frozen=True, eq=False)
class CheckOutcome:
    """Check views refined (``checked``) and their figures."""

    checked: CheckedClamping
    figures: CheckViewFigures


def refine_at_check_views(
    model: RegistrationModel,
    calibrated: CellModel,
    views: CheckViews,
    scan: BladeScanData,
    T_E_W: FloatArray,
    *,
    view_spread: float,
    prior_sigma: float | None = None,
    per_strip: int,
    settings: RegistrationSettings | None = None,
) -> CheckOutcome:
    """Refine the merged clamping ``T_E_W`` (4, 4) mm at each check view of ``scan``.

    :func:`check_clampings` (which refuses readings not taken at the views' targets) with the
    prior's σ ``prior_sigma`` mm, or :func:`libcal.registration.local_prior_sigma` of the merged
    registration's ``view_spread`` mm. Raises ValueError as :func:`check_clampings`.
    """
    sigma = local_prior_sigma(view_spread) if prior_sigma is None else prior_sigma
    checked = check_clampings(
        model, calibrated, views, scan.points_S, scan.pose_index, scan.q, T_E_W,
        prior_sigma=sigma, settings=registration_settings() if settings is None else settings,
    )  # fmt: skip
    return CheckOutcome(checked, check_view_figures(checked, scan, per_strip))


#: Takes the check views: joint targets ``(K, n)`` rad in, their scan (readings at the views) out.
CheckScanner = Callable[[FloatArray], BladeScanData]


@dataclass(frozen=True)
class CheckRequest:
    """Check views for :func:`plan_registered_path`.

    Attributes
    ----------
    take : scans the blade at the views' joint targets.
    views : views planned already (a check-views file), or None to plan ``per_strip`` per strip
        ``retract`` mm off the belt.
    prior_sigma : the local prior's σ, mm; None: from the merged registration's view spread.
    required : with no view accepted, refuse rather than plan on the merged clamping.
    """

    take: CheckScanner
    views: CheckViews | None = None
    per_strip: int = 3
    retract: float = 50.0
    prior_sigma: float | None = None
    required: bool = False


#: Why a path was not planned: the registration refused, the check views cannot be taken, or none
#: of them was accepted (with :attr:`CheckRequest.required`).
Refusal = Literal["registration", "check-views-unreachable", "no-check-view-accepted"]


class StepError(ValueError):
    """Unusable input at a step of :func:`transform_path` (``step``: ``scan`` or ``check views``)."""

    def __init__(self, step: str, message: str) -> None:
        super().__init__(message)
        self.step = step


@dataclass(frozen=True, eq=False)
class PathOutcome:
    """What the blade workflow did.

    Attributes
    ----------
    registration : the merged registration's figures (None where it was read, not made, here).
    refusal, refusal_kind : why no path was planned, or None.
    check : the check views' figures, when they were taken.
    plan : the joint path, unless refused.
    program : the robot program of a feasible plan, when asked for and within reach.
    program_error : why a feasible plan has no program (the approach or retract out of reach).
    """

    registration: RegistrationFigures | None
    refusal: str | None = None
    refusal_kind: Refusal | None = None
    check: CheckViewFigures | None = None
    plan: JointPath | None = None
    program: RobotProgram | None = None
    program_error: str | None = None


def plan_registered_path(
    calibrated: CellModel,
    nominal: CellModel,
    model: RegistrationModel | None,
    path: GrindingPath,
    T_E_W: FloatArray,
    *,
    view_spread: float,
    T_T_S: FloatArray | None = None,
    check: CheckRequest | None = None,
    settings: RegistrationSettings | None = None,
    program: bool = True,
    header: tuple[tuple[str, str], ...] = (),
    clearance: float = 30.0,
    air_speed: float = 200.0,
    registration: RegistrationFigures | None = None,
) -> PathOutcome:
    """Plan ``path`` for the blade registered at ``T_E_W`` (4, 4) mm, refined at check views if asked.

    With ``check``, the views (given, or planned by :func:`blade_check_views`) are scanned with
    ``check.take`` and each refines the clamping (:func:`refine_at_check_views`; ``view_spread`` mm
    of the merged registration sets the prior's σ); the path then uses the clampings they give
    (:func:`plan_blade_path`), or ``T_E_W`` where none was accepted. With ``program``, a feasible
    plan gets its robot program (:func:`blade_program` with ``header``, ``clearance`` mm,
    ``air_speed`` mm/s). ``registration`` is carried into the outcome; ``model`` (the CAD
    model) is needed with ``check`` only.

    Raises
    ------
    StepError
        ``check views``: the check scan does not fit the views.
    ValueError
        ``check`` without a ``model``.
    """
    checked: CheckedClamping | None = None
    figures: CheckViewFigures | None = None
    if check is not None:
        if model is None:
            raise ValueError("model: check views are registered against the CAD model; none given")
        views = check.views
        if views is None:
            try:
                views = blade_check_views(
                    calibrated, nominal, path, T_E_W, T_T_S, per_strip=check.per_strip, retract=check.retract
                )
            except ValueError as exc:
                return PathOutcome(registration, str(exc), "check-views-unreachable")
        scan = check.take(views.q)
        try:
            outcome = refine_at_check_views(
                model, calibrated, views, scan, T_E_W, view_spread=view_spread,
                prior_sigma=check.prior_sigma, per_strip=check.per_strip, settings=settings,
            )  # fmt: skip
        except ValueError as exc:
            raise StepError("check views", str(exc)) from None
        figures = outcome.figures
        if figures.n_accepted:
            checked = outcome.checked
        elif check.required:
            return PathOutcome(registration, "no check view accepted", "no-check-view-accepted", figures)
    plan = plan_blade_path(calibrated, nominal, path, T_E_W, T_T_S, checked)
    robot_program, error = None, None
    if program and plan.feasible:
        try:
            robot_program = blade_program(
                calibrated, nominal, path, plan, T_E_W, T_T_S,
                clearance=clearance, air_speed=air_speed, header=header,
            )  # fmt: skip
        except ValueError as exc:  # the path is feasible: what is left is the clearance's reach
            error = str(exc)
    return PathOutcome(registration, check=figures, plan=plan, program=robot_program, program_error=error)


def transform_path(
    calibrated: CellModel,
    nominal: CellModel,
    model: RegistrationModel,
    path: GrindingPath,
    scan: BladeScanData,
    *,
    T_E_W_prior: FloatArray | None = None,
    T_T_S: FloatArray | None = None,
    settings: RegistrationSettings | None = None,
    check: CheckRequest | None = None,
    program: bool = True,
    header: tuple[tuple[str, str], ...] = (),
) -> PathOutcome:
    """Register ``scan`` on the ``calibrated`` cell (:func:`register_blade`) and, if accepted, plan
    ``path`` on it (:func:`plan_registered_path`): the path transformer's one call.

    A refused registration is an outcome with ``refusal_kind`` ``registration`` and no plan.

    Raises
    ------
    StepError
        ``scan``: the scan is unusable (shapes, readings); ``check views``: the check scan is.
    """
    try:
        res = register_blade(model, calibrated, scan, T_E_W_prior=T_E_W_prior, settings=settings)
    except ValueError as exc:
        raise StepError("scan", str(exc)) from None
    figures = registration_figures(res)
    if not res.accepted:
        return PathOutcome(figures, res.message, "registration")
    return plan_registered_path(
        calibrated, nominal, model, path, res.T_E_W, view_spread=figures.view_spread, T_T_S=T_T_S,
        check=check, settings=settings, program=program, header=header, registration=figures,
    )  # fmt: skip
