"""Helpers of the integration tests: free ports, joint targets, the coarse blade settings."""

from __future__ import annotations

import socket

import numpy as np

from libcal import MeasurementVolume
from libcal.simulation import paper_cell, physical_poses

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


def free_base_port(n: int = 4) -> int:
    """A port p such that p..p+n-1 were free on 127.0.0.1 just now."""
    while True:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            base = int(s.getsockname()[1])
        if base + n < 65535 and all(_free(base + i) for i in range(n)):
            return base


def _free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True
