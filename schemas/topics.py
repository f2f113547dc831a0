"""Every Zenoh key expression of a cell, built in one place.

A cell's keys live under ``cell/{cell_id}/``; services announce themselves with liveliness tokens
at ``cell/{cell_id}/alive/{service}``. No other module spells a key.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Final, Literal

from schemas.store import CELL_ID_PATTERN

#: The processes of a cell, as they name their liveliness tokens.
Service = Literal["robot_adapter", "scanner_adapter", "calibration_solver", "path_transformer"]
SERVICES: Final[tuple[Service, ...]] = (
    "robot_adapter",
    "scanner_adapter",
    "calibration_solver",
    "path_transformer",
)

_CELL_ID = re.compile(CELL_ID_PATTERN)


@dataclass(frozen=True)
class Topics:
    """The key expressions of one cell.

    Attributes
    ----------
    cell_id : the cell's identifier (a safe directory name, as the lifecycle store uses).
    """

    cell_id: str

    def __post_init__(self) -> None:
        if not _CELL_ID.match(self.cell_id):
            raise ValueError(f"cell_id: expected a name matching {CELL_ID_PATTERN}, got {self.cell_id!r}")

    @property
    def root(self) -> str:
        """``cell/{cell_id}``."""
        return f"cell/{self.cell_id}"

    @property
    def scanner_scan(self) -> str:
        """Queryable of the scanner adapter: one scan per query."""
        return f"{self.root}/scanner/scan"

    @property
    def robot_state(self) -> str:
        """Queryable of the robot adapter: joint readings and the nominal flange pose."""
        return f"{self.root}/robot/state"

    @property
    def robot_move(self) -> str:
        """Queryable of the robot adapter: a joint-target move, replied when settled."""
        return f"{self.root}/robot/move"

    @property
    def robot_sweep(self) -> str:
        """Queryable of the robot adapter: a sweep about the current pose, replied when back."""
        return f"{self.root}/robot/sweep"

    @property
    def calibration_job(self) -> str:
        """Queryable of the calibration solver: start or cancel a job."""
        return f"{self.root}/calibration/job"

    @property
    def calibration_progress(self) -> str:
        """Publication of the calibration solver: one progress event per step."""
        return f"{self.root}/calibration/progress"

    @property
    def calibration_result(self) -> str:
        """Publication of the calibration solver: one result event per finished job."""
        return f"{self.root}/calibration/result"

    @property
    def path_transform(self) -> str:
        """Queryable of the path transformer: blade registration and path transformation."""
        return f"{self.root}/path/transform"

    def alive(self, service: Service) -> str:
        """Liveliness token of ``service``."""
        if service not in SERVICES:
            raise ValueError(f"service: unknown {service!r}; choose one of {list(SERVICES)}")
        return f"{self.root}/alive/{service}"

    @property
    def alive_any(self) -> str:
        """Key expression matching every service's liveliness token."""
        return f"{self.root}/alive/*"

    def service_of(self, key: str) -> str:
        """The service name of a liveliness key ``cell/{cell_id}/alive/{service}``.

        Raises
        ------
        ValueError
            ``key`` is not a liveliness key of this cell.
        """
        prefix = f"{self.root}/alive/"
        name = key[len(prefix) :] if key.startswith(prefix) else ""
        if not name or "/" in name:
            raise ValueError(f"key: {key!r} is not a liveliness key under {prefix!r}")
        return name
