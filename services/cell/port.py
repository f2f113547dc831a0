"""The cell as a calibration job and a blade scan see it: move, read, scan.

One protocol for every consumer (the solver's jobs, the path transformer's scans); the bus
implements it as :class:`services.cell.remote.BusCell`, tests with in-process simulated cells.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from libcal import FloatArray
from schemas.motion import RobotState
from schemas.scan import ScanTarget


class CellPort(Protocol):
    """What a job or a scan needs of the cell."""

    def move(self, q: FloatArray) -> RobotState:
        """Move to joint targets ``q`` (n,) rad; the readings once settled."""
        ...

    def state(self) -> RobotState:
        """The robot's readings now."""
        ...

    def scan(self, pitch_scale: float | None, target: ScanTarget = "sphere") -> np.ndarray:
        """One scan ``(M, 3)`` float32 mm in {S}, of the calibration sphere or of the blade."""
        ...
