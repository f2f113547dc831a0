"""Helpers of the integration tests: free ports, joint targets, the coarse blade settings."""

from __future__ import annotations

import numpy as np

from libcal import MeasurementVolume
from libcal.planning import physical_poses
from libcal.simulation import paper_cell
from services.cell.ports import free_base_port

__all__ = ["BLADE_MESH", "CELL", "MODEL_SPACING", "free_base_port", "joint_targets"]

#: The cell id of the integration cell.
CELL = "it"
#: Coarse blades (sections along the span, points per side) and CAD sampling (mm) keep a
#: registration under a second.
BLADE_MESH = (60, 40)
MODEL_SPACING = 1.5


def joint_targets(n: int, seed: int) -> tuple[tuple[float, ...], ...]:
    """``n`` joint targets (rad) that show the sphere to the scanner in the seed paper's cell."""
    _, nominal = paper_cell()
    q = physical_poses(nominal, MeasurementVolume(), n, np.random.default_rng(seed))
    return tuple(tuple(float(x) for x in row) for row in q)
