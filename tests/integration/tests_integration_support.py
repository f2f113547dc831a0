"""Helpers of the integration tests: free ports, joint targets, the coarse blade settings."""

from __future__ import annotations

import numpy as np
from cell_processes import BLADE_MESH, CELL, MODEL_SPACING

from libcal import MeasurementVolume
from libcal.simulation import paper_cell, physical_poses
from services.cell.ports import free_base_port

__all__ = ["BLADE_MESH", "CELL", "MODEL_SPACING", "free_base_port", "joint_targets"]


def joint_targets(n: int, seed: int) -> tuple[tuple[float, ...], ...]:
    """``n`` joint targets (rad) that show the sphere to the scanner in the seed paper's cell."""
    _, nominal = paper_cell()
    q = physical_poses(nominal, MeasurementVolume(), n, np.random.default_rng(seed))
    return tuple(tuple(float(x) for x in row) for row in q)
