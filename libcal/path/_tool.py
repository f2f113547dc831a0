"""The tool frame {T} (the belt's contact point) and the contact convention between {T} and {P}.

{T}: origin at the belt's contact point, z_T the belt's outward surface normal there (pointing
from the belt towards the part), x_T along the contact wheel's axis. At contact the part's frame
{P} (origin on the blade, z_P the blade's outward normal, x_P the strip axis) must sit at the
origin of {T} with its normal opposite the belt's: z_P = −z_T, x_P = x_T, y_P = −y_T, i.e.
``T_T_P = Rx(π)`` (:data:`T_T_P_CONTACT`).

The belt is fixed in the world, so the cell configuration gives it in the world frame {S} as
``T_T_S``; eq. (1)'s ``T_T_B`` is then ``T_T_S · T_S_B`` with the *calibrated* ``T_S_B``
(:func:`tool_in_base`). A belt given in {B} would be wrong after calibration: the base offsets
a₀, α₀, d₁, θ₁ duplicate ``T_S_B`` (BRIEF §2), so the calibrated {B} is only defined together with
its ``T_S_B`` — a 3.5 mrad difference in θ₁ alone moves a belt 2.6 m out by 9 mm.
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray, as_transform
from libcal.cell import CellModel
from libcal.frames import euler_xyz_deg_to_matrix, invert, make_transform, rot_x

#: The desired contact frame in the tool frame: coincident origins, opposed normals.
T_T_P_CONTACT: FloatArray = make_transform(rot_x(np.array(np.pi)), np.zeros(3))

#: The simulated cell's belt in {S}: X-Y-Z angles (31°, −3°, −2°), (130, 30, 865) mm — 865 mm in
#: front of the scanner, where the blade is scanned, so the grinding poses lie in the region of
#: joint space that the calibration and the scans cover (a belt 2.6 m away, e.g. at (1577, 1649,
#: 1860) mm, sees 0.8 mm held-out error from the same calibration). From there the IRB6650S
#: holding the nominal 900 mm blade on the nominal clamp grinds the whole raster path of both sides
#: in one arm configuration. Nothing occludes the scanner in the simulation.
_T_S_T_DEFAULT = make_transform(
    euler_xyz_deg_to_matrix(np.array([31.0, -3.0, -2.0])), np.array([130.0, 30.0, 865.0])
)


def default_belt_frame() -> FloatArray:
    """``T_T_S`` (4, 4): the world (scanner) frame {S} in the simulated cell's belt frame {T}, mm."""
    return np.asarray(invert(_T_S_T_DEFAULT))


def tool_in_base(T_T_S: FloatArray, cell: CellModel) -> FloatArray:
    """``T_T_B = T_T_S · T_S_B`` (4, 4) mm: the belt in the base frame of ``cell`` (the calibrated model)."""
    return np.asarray(as_transform(T_T_S, "T_T_S") @ cell.T_S_B)
