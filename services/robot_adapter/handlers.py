"""Robot-adapter handlers: plain functions from requests to replies over a :class:`RobotDriver`."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

import numpy as np

from libcal import FloatArray
from schemas.motion import MoveReply, MoveRequest, RobotState
from services.robot_adapter.driver import Reading, RobotDriver


def _transform(T: FloatArray | None) -> Any:
    return None if T is None else np.asarray(T).tolist()


def robot_state(reading: Reading) -> RobotState:
    """The bus message of a controller reading."""
    return RobotState(
        q=tuple(float(x) for x in reading.q),
        T_B_E=_transform(reading.T_B_E),
        moving=reading.moving,
        stamp=datetime.now(UTC),
        simulated_T_B_E=_transform(reading.simulated_T_B_E),
    )


def read_state(driver: RobotDriver) -> RobotState:
    """Where the robot is now."""
    return robot_state(driver.read())


def move(driver: RobotDriver, request: MoveRequest) -> MoveReply:
    """Move to ``request.q``; the reply carries the readings once settled.

    Raises
    ------
    Refused
        Targets outside the joint limits, the wrong number of joints, or a move under way.
    """
    duration = driver.move(np.asarray(request.q), request.speed)
    return MoveReply(request_id=request.request_id, state=read_state(driver), duration_s=duration)
