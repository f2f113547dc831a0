"""The tool frame {T} (the belt's contact point) and the contact convention between {T} and {P}.

{T}: origin at the belt's contact point, z_T the belt's outward surface normal there (pointing
from the belt towards the part), x_T along the contact wheel's axis. At contact the part's frame
{P} (origin on the blade, z_P the blade's outward normal, x_P the strip axis) must sit at the
origin of {T} with its normal opposite the belt's: z_P = −z_T, x_P = x_T, y_P = −y_T, i.e.
``T_T_P = Rx(π)`` (:data:`T_T_P_CONTACT`).
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.frames import euler_xyz_deg_to_matrix, invert, make_transform, rot_x

#: The desired contact frame in the tool frame: coincident origins, opposed normals.
T_T_P_CONTACT: FloatArray = make_transform(rot_x(np.array(np.pi)), np.zeros(3))

#: The simulated cell's belt contact frame in {B}: X-Y-Z angles (−34°, 76°, 4°), (2630, 40, 150) mm.
#: Chosen so that the IRB6650S holding the nominal 900 mm blade on the nominal clamp grinds the whole
#: raster path of both sides in one arm configuration (shoulder front, elbow up, wrist not flipped).
_T_B_T_DEFAULT = make_transform(
    euler_xyz_deg_to_matrix(np.array([-34.0, 76.0, 4.0])), np.array([2630.0, 40.0, 150.0])
)


def default_belt_frame() -> FloatArray:
    """``T_T_B`` (4, 4): the simulated cell's robot base {B} in the belt's contact frame {T}, mm."""
    return np.asarray(invert(_T_B_T_DEFAULT))
