"""The public array aliases of libcal's signatures (import them from :mod:`libcal`).

The aliases carry the dtype; the shape and the unit are the documented convention each name stands
for (NumPy's typing cannot check shapes). Frames and units as everywhere: ``T_a_b`` maps b into a,
mm and rad, batch first.
"""

from __future__ import annotations

from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

#: Any float array (float64 in practice: :func:`libcal._validation.as_array` converts to it).
FloatArray: TypeAlias = NDArray[np.floating[Any]]
#: ``(N, 3)`` points or vectors, mm, in the frame the name says (``centres_S``: in {S}).
Points3: TypeAlias = FloatArray
#: ``(N, n)`` joint positions of an ``n``-axis robot, rad (mm for a linear axis).
Joints: TypeAlias = FloatArray
#: ``(N, 4, 4)`` homogeneous rigid transforms ``T_a_b``, translation in mm.
SE3Batch: TypeAlias = FloatArray

__all__ = ["FloatArray", "Joints", "Points3", "SE3Batch"]
