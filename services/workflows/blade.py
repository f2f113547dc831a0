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
    default_belt_frame,
    plan_check_views,
    plan_joint_path,
    tool_in_base,
    waypoint_clampings,
)
from libcal.registration import LocalClampings, RegistrationResult
from libcal.simulation import (
    BladeScan,
    BladeScanner,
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


def simulate_blade_scan(spec: BladeSpec, mesh: Mesh, settings: BladeScanSettings) -> SimulatedBladeScan:
    """Scan ``mesh`` ({W}, mm; shaped like ``spec``) clamped with a random error on the simulated cell.

    The cell is the seed's IRB6650S with its Table II errors (:func:`libcal.simulation.paper_cell`,
    the true cell of ``grindcell simulate`` and of the scanner adapter); the views of both sides
    are planned on its nominal model for the nominal clamping.

    Raises
    ------
    ValueError
        A view is out of reach, or a setting is out of range.
    """
    rng = np.random.default_rng(settings.seed)
    true, nominal = paper_cell()
    T_nominal = nominal_blade_clamping()
    T_true = random_clamping(
        T_nominal, rng, max_offset=settings.max_offset, max_angle_deg=settings.max_angle_deg
    )
    q = blade_scan_poses(nominal, Blade(spec, mesh), T_nominal, views_per_side=settings.views_per_side)
    scanner = BladeScanner(n_x=settings.n_x, n_y=settings.n_y, sigma_z=settings.sigma_z)
    scan = scan_blade(
        true,
        q,
        mesh,
        T_true,
        rng,
        scanner=scanner,
        fixture_E=clamp_fixture(spec) if settings.fixture else None,
        repeatability=settings.repeatability,
    )
    return SimulatedBladeScan(scan, T_true, T_nominal)
