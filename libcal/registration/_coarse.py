"""Starting alignments without a prior: the principal axes of scan and model, all four proper sign choices."""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.frames import make_transform
from libcal.registration._model import RegistrationModel, principal_axes

#: Proper (det +1) sign flips of a principal-axes frame.
_FLIPS = (
    np.diag([1.0, 1.0, 1.0]),
    np.diag([1.0, -1.0, -1.0]),
    np.diag([-1.0, 1.0, -1.0]),
    np.diag([-1.0, -1.0, 1.0]),
)


def principal_axes_candidates(model: RegistrationModel, points_E: FloatArray) -> FloatArray:
    """Candidates ``T_W_E`` ``(4, 4, 4)``: the scan's principal axes onto the model's, 4 proper sign choices.

    ``points_E`` (N, 3) mm is the scan in {E}. A blade's span, chord and thickness extents differ
    enough for the axes to be well defined; which way each points is not, hence the four candidates.
    """
    c, A = principal_axes(points_E)
    out = []
    for D in _FLIPS:
        R = model.axes @ D @ A.T
        out.append(make_transform(R, model.centroid - R @ c))
    return np.asarray(out)
