"""Simulated blade scans for ``grindcell scan-blade``: the blade clamped with a random error on the
simulated cell, scanned at views of both sides or at a path's check views.

The one blade workflow that may use :mod:`libcal.simulation` (the truth and the synthetic
scanner); production code plans and registers through :mod:`services.workflows.blade`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal import CellModel
from libcal._validation import FloatArray
from libcal.blade import Blade, BladeSpec, Mesh
from libcal.path import blade_scan_poses, nominal_blade_clamping
from libcal.simulation import (
    BladeScan,
    BladeScanner,
    belt_occluder,
    clamp_fixture,
    paper_cell,
    random_clamping,
    scan_blade,
)
from services.workflows.blade import belt_frame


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
    occluder = belt_occluder(belt_frame(T_T_S)) if belt else None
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
    occluder = belt_occluder(belt_frame(T_T_S)) if belt else None
    scan = _scan_clamped(true, spec, mesh, q, T_true, rng, settings, occluder)
    return SimulatedBladeScan(scan, T_true, nominal_blade_clamping())
