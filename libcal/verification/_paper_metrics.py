"""The seed paper's Section IV-A figures: all scans mapped into {E} should form one 60 mm sphere."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array, as_batch
from libcal.cell import CellModel
from libcal.fitting import fit_sphere_algebraic, refine_sphere
from libcal.frames import invert, transform_points


@dataclass(frozen=True)
class PaperMetrics:
    """The seed's eq. (27)–(29) figures for one model, mm. They need no ground truth.

    Attributes
    ----------
    mean_centre_E : (3,) mean of the scans' fitted centres mapped into {E}.
    diameter : of one free-radius sphere fitted to all points of all scans mapped into {E}.
    e : ``|diameter − d_given|`` (eq. 27).
    e_max_plus, e_max_minus, e_std : largest positive and negative distance deviation of the
        points from that mean sphere, and their standard deviation (eq. 28). The paper's wording
        ("distance deviations of the mean sphere centre to each approximated sphere centre") is
        read as the points' radial deviations: its e_std of 0.0254 mm is a scanner's noise level.
    centre_spread_max, centre_spread_rms : distances of the scans' centres in {E} from their mean.
    n_points, n_scans : what was used.
    """

    mean_centre_E: FloatArray
    diameter: float
    e: float
    e_max_plus: float
    e_max_minus: float
    e_std: float
    centre_spread_max: float
    centre_spread_rms: float
    n_points: int
    n_scans: int


def paper_metrics(
    model: CellModel,
    q: FloatArray,
    clouds: Sequence[FloatArray],
    centres_S: FloatArray,
    *,
    d_given: float = 60.0,
) -> PaperMetrics:
    """Map every scan into {E} with ``model`` and measure how well they form the criterion sphere.

    Parameters
    ----------
    model : the calibrated (or, for "before", the nominal) cell.
    q : (N, n) joint readings of the scans, rad.
    clouds : N point clouds (M_j, 3) in {S}, mm — the sphere's points only (e.g. each fit's
        inliers).
    centres_S : (N, 3) each scan's fitted centre in {S}, mm.
    d_given : the criterion sphere's diameter, mm.
    """
    q = as_batch(q, (model.robot.n_joints,), "q")
    c_S = as_array(centres_S, (len(q), 3), "centres_S")
    if len(clouds) != len(q):
        raise ValueError(f"clouds: {len(clouds)} clouds for {len(q)} poses")
    T_E_S = invert(model.T_S_E(q))
    pts_E = np.concatenate(
        [transform_points(T_E_S[j], as_array(c, (None, 3), f"clouds[{j}]")) for j, c in enumerate(clouds)]
    )
    centres_E = transform_points(T_E_S, c_S)
    mean_centre = centres_E.mean(axis=0)
    start = fit_sphere_algebraic(pts_E)
    sphere = refine_sphere(pts_E, start.centre, start.radius, fix_radius=False)
    dev = np.linalg.norm(pts_E - sphere.centre, axis=1) - sphere.radius
    spread = np.linalg.norm(centres_E - mean_centre, axis=1)
    diameter = 2.0 * sphere.radius
    return PaperMetrics(
        mean_centre_E=mean_centre,
        diameter=diameter,
        e=abs(diameter - d_given),
        e_max_plus=float(dev.max()),
        e_max_minus=float(dev.min()),
        e_std=float(dev.std()),
        centre_spread_max=float(spread.max()),
        centre_spread_rms=float(np.sqrt(np.mean(spread**2))),
        n_points=len(pts_E),
        n_scans=len(q),
    )
