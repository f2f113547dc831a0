"""Scan views of a clamped blade: the nominal clamping, and robot poses that show each side to the scanner.

Production geometry: the path transformer plans its blade scans here, and so does the simulated
scanner (:func:`libcal.simulation.scan_blade` takes the poses it is given).
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray, as_transform
from libcal.blade import Blade
from libcal.cell import CellModel
from libcal.frames import invert, make_transform, rot_x, rot_y, rot_z, rotvec_to_matrix
from libcal.kinematics import inverse_kinematics

#: How far the nominal clamping puts the root block's bottom face out along z_E, mm.
NOMINAL_STANDOFF = 60.0


def nominal_blade_clamping(
    standoff: float = NOMINAL_STANDOFF, rotvec: FloatArray | None = None
) -> FloatArray:
    """Nominal ``T_E_W`` (4, 4) mm: the root block's bottom face ``standoff`` mm out along z_E.

    ``rotvec`` (3,) rad turns {W} in {E} (a rotation vector; default: axes aligned).

    Raises
    ------
    ValueError
        ``standoff`` not finite, or ``rotvec`` not 3 finite numbers.
    """
    if not np.isfinite(standoff):
        raise ValueError(f"standoff: expected a finite length in mm, got {standoff!r}")
    R: FloatArray = np.eye(3)
    if rotvec is not None:
        r = np.asarray(rotvec, dtype=np.float64)
        if r.shape != (3,) or not np.isfinite(r).all():
            raise ValueError(f"rotvec: expected 3 finite numbers (rad), got {np.asarray(rotvec).tolist()!r}")
        R = rotvec_to_matrix(r)
    return make_transform(R, np.array([0.0, 0.0, float(standoff)]))


def blade_scan_poses(
    nominal: CellModel,
    blade: Blade,
    T_E_W: FloatArray,
    *,
    views_per_side: int = 2,
    depth: float = 850.0,
    tilt_deg: float = 20.0,
    pitch_deg: float = 30.0,
    q_near: FloatArray | None = None,
) -> FloatArray:
    """Joint readings ``(K, n)`` rad that show each blade side to the scanner, planned on ``nominal``.

    For each side, ``views_per_side`` views along the span: the span lies across the field of
    view (along ±x_S), the side's mean normal faces the scanner tilted by ±``tilt_deg`` about the
    span, and the view's span station sits ``depth`` mm in front of the scanner. Every view is
    pitched by ``pitch_deg`` about y_S so that the faces normal to the span (the tip cap and the
    root block's top face, normal +z_W) face the scanner at 90° − ``pitch_deg`` incidence: without
    them nothing pins the blade along a near-symmetry of a twisted airfoil (a screw along the span),
    and calibration errors of a tenth of a millimetre between the views slide the registration by
    millimetres along it. A view is spun 180° about z_S when that reaches and the first spin does
    not, or, given ``q_near`` ``(n,)`` rad (e.g. the grinding path's joints), the spin whose
    solution lies nearest it.

    Raises
    ------
    ValueError
        If a view is out of reach of the nominal robot.
    """
    T_E_W = as_transform(T_E_W, "T_E_W")
    spec = blade.spec
    T_B_S = invert(nominal.T_S_B)
    poses = []
    stations = (np.arange(views_per_side) + 0.5) / views_per_side
    for side in (-1.0, 1.0):
        for k, s in enumerate(stations):
            # Side normal of the mid-span section: −y_W (pressure) or +y_W (suction), twisted.
            n_W = rot_z(spec.twist * s) @ np.array([0.0, side, 0.0])
            centre_W = np.array([0.0, 0.0, spec.root_height + s * spec.span])
            z_W = np.array([0.0, 0.0, 1.0])
            # Rows are x_S, y_S, z_S in {W}: the span along x_S, the side normal towards the scanner.
            R_view = np.stack([z_W, np.cross(-n_W, z_W), -n_W])
            tilt = rot_x(np.deg2rad(tilt_deg * (1 if k % 2 == 0 else -1)))
            pitch = rot_y(np.deg2rad(pitch_deg))
            reached = []
            for spin in (0.0, np.pi):
                R_S_W = rot_z(np.array(spin)) @ pitch @ tilt @ R_view
                t = np.array([0.0, 0.0, depth]) - R_S_W @ centre_W
                T_S_E = make_transform(R_S_W, t) @ invert(T_E_W)
                sol = inverse_kinematics(nominal.robot, T_B_S @ T_S_E, q_near=q_near)
                if sol.converged[0]:
                    reached.append(sol.q[0])
                    if q_near is None:
                        break
            if not reached:
                raise ValueError(f"blade_scan_poses: view side {side:+.0f} station {s:.2f} is out of reach")
            poses.append(
                reached[0] if q_near is None else min(reached, key=lambda q: np.abs(q - q_near).max())
            )
    return np.asarray(poses)
