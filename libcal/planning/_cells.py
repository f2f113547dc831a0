"""The built-in cells' geometry: where the scanner stands (``T_S_B``) and the sphere sits on the
flange (``c_E``) in the seed paper's cell and in the UR10 cell.

Production geometry (the built-in set-ups of :mod:`libcal.planning` are built on it); the
simulation takes the same values as its truth (:func:`libcal.simulation.paper_cell`).
"""

from __future__ import annotations

import numpy as np

from libcal.frames import euler_xyz_deg_to_matrix, make_transform

#: Seed Section IV-A: the true ``T_S_B`` (X-Y-Z angles −91°, −8°, −1°; mm) and ``c_E`` (mm).
PAPER_T_S_B = make_transform(
    euler_xyz_deg_to_matrix(np.array([-91.0, -8.0, -1.0])), np.array([-1036.0, 1545.0, 1536.0])
)
PAPER_C_E = np.array([-35.0, 17.0, 360.0])

#: The UR10 cell's ``T_S_B`` (mm): the scanner looks back at the robot along −x of the base from
#: 950 mm in front of it, so the middle of the measurement volume lies 700 mm in front of the
#: base, 200 mm up.
UR10_T_S_B = np.linalg.inv(
    make_transform(
        np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]), np.array([950.0, 0.0, 200.0])
    )
)
#: The UR10 cell's sphere centre on the flange (mm): 150 mm out, slightly off-axis.
UR10_C_E = np.array([12.0, -8.0, 150.0])
