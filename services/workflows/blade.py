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
    register_locally,
)
from libcal.simulation import (
    BladeScan,
    BladeScanner,
    belt_occluder,
    blade_scan_poses,
    clamp_fixture,
    nominal_blade_clamping,
    paper_cell,
    random_clamping,
    scan_blade,
)
from schemas.path_transform import RegistrationFigures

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


def _belt(T_T_S: FloatArray | None) -> FloatArray:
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
    T_T_B = tool_in_base(_belt(T_T_S), calibrated)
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
    T_T_B = tool_in_base(_belt(T_T_S), calibrated)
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
    T_T_B = tool_in_base(_belt(T_T_S), calibrated)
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


@dataclass(frozen=True)
class BladeScanSettings:
    """How the simulated blade scan is taken; lengths mm, angles degrees where named so.

    Attributes
    ----------
    views_per_side : scan views of each blade side (poses ``2·views_per_side``).
    seed : seeds the clamping error, the scanner noise and the stray points.
    max_offset, max_angle_deg : the true clamping is off nominal by up to these (uniform cube, angle).
    n_x, n_y : the scanner's ray grid.
    sigma_z : scanner noise along the ray, mm.
    fixture : the clamping fixture is in the scene (clutter).
    repeatability : ISO 9283 RP of the robot at the scan poses, mm.
    """

    views_per_side: int = 2
    seed: int = 0
    max_offset: float = 3.0
    max_angle_deg: float = 3.0
    n_x: int = 400
    n_y: int = 240
    sigma_z: float = 0.02
    fixture: bool = True
    repeatability: float = 0.0


@dataclass(frozen=True, eq=False)
class SimulatedBladeScan:
    """A simulated scan and the truth it was taken from.

    Attributes
    ----------
    scan : the clouds in {S} (mm), pose of each point, joint readings (rad).
    T_E_W : (4, 4) the true clamping, in the true cell's {E}, mm.
    T_E_W_nominal : (4, 4) the nominal clamping the views were planned for, mm.
    """

    scan: BladeScan
    T_E_W: FloatArray
    T_E_W_nominal: FloatArray


def _clamped(settings: BladeScanSettings, T_E_W: FloatArray | None) -> tuple[np.random.Generator, FloatArray]:
    """The scan's random stream and the true clamping (4, 4) mm: ``T_E_W``, or drawn off nominal.

    The clamping is drawn from the stream either way, so its noise is the same for a given seed.
    """
    rng = np.random.default_rng(settings.seed)
    drawn = random_clamping(
        nominal_blade_clamping(), rng, max_offset=settings.max_offset, max_angle_deg=settings.max_angle_deg
    )
    return rng, drawn if T_E_W is None else np.asarray(T_E_W, dtype=np.float64)


def _scan_clamped(
    true: CellModel,
    spec: BladeSpec,
    mesh: Mesh,
    q: FloatArray,
    T_E_W: FloatArray,
    rng: np.random.Generator,
    settings: BladeScanSettings,
    occluders_S: Mesh | None = None,
) -> BladeScan:
    """Scan ``mesh`` clamped at ``T_E_W`` (4, 4) mm on the ``true`` cell at readings ``q`` (K, n) rad."""
    scanner = BladeScanner(n_x=settings.n_x, n_y=settings.n_y, sigma_z=settings.sigma_z)
    return scan_blade(
        true,
        q,
        mesh,
        T_E_W,
        rng,
        scanner=scanner,
        fixture_E=clamp_fixture(spec) if settings.fixture else None,
        repeatability=settings.repeatability,
        occluders_S=occluders_S,
    )


def simulate_blade_scan(
    spec: BladeSpec,
    mesh: Mesh,
    settings: BladeScanSettings,
    T_E_W: FloatArray | None = None,
    *,
    T_T_S: FloatArray | None = None,
    belt: bool = False,
) -> SimulatedBladeScan:
    """Scan ``mesh`` ({W}, mm; shaped like ``spec``) clamped with a random error on the simulated cell.

    The cell is the seed's IRB6650S with its Table II errors (:func:`libcal.simulation.paper_cell`,
    the true cell of ``grindcell simulate`` and of the scanner adapter); the views of both sides
    are planned on its nominal model for the nominal clamping. ``T_E_W`` (4, 4) mm, in the true
    cell's {E}, replaces the random clamping (e.g. the truth of an earlier scan); with ``belt``
    the belt at ``T_T_S`` is in the scene too, as for :func:`simulate_check_scan`.

    Raises
    ------
    ValueError
        A view is out of reach, or a setting is out of range.
    """
    rng, T_true = _clamped(settings, T_E_W)
    true, nominal = paper_cell()
    T_nominal = nominal_blade_clamping()
    q = blade_scan_poses(nominal, Blade(spec, mesh), T_nominal, views_per_side=settings.views_per_side)
    occluder = belt_occluder(_belt(T_T_S)) if belt else None
    scan = _scan_clamped(true, spec, mesh, q, T_true, rng, settings, occluder)
    return SimulatedBladeScan(scan, T_true, T_nominal)


def simulate_check_scan(
    spec: BladeSpec,
    mesh: Mesh,
    q: FloatArray,
    settings: BladeScanSettings,
    T_E_W: FloatArray | None = None,
    *,
    T_T_S: FloatArray | None = None,
    belt: bool = True,
) -> SimulatedBladeScan:
    """Scan ``mesh`` as :func:`simulate_blade_scan` does, but at joint readings ``q`` (K, n) rad.

    For the scan at the check views (:attr:`CheckViews.q`): the blade next to the belt, which with
    ``belt`` is in the scene as clutter (:func:`libcal.simulation.belt_occluder` at ``T_T_S``
    (4, 4) mm, default the simulated cell's). ``T_E_W`` as for :func:`simulate_blade_scan` — pass
    the main scan's truth to scan the same clamping; ``settings.views_per_side`` is not used.

    Raises
    ------
    ValueError
        On shapes, or a setting out of range.
    """
    rng, T_true = _clamped(settings, T_E_W)
    true, _ = paper_cell()
    occluder = belt_occluder(_belt(T_T_S)) if belt else None
    scan = _scan_clamped(true, spec, mesh, q, T_true, rng, settings, occluder)
    return SimulatedBladeScan(scan, T_true, nominal_blade_clamping())
