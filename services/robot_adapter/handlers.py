"""Robot-adapter handlers: plain functions from requests to replies over a :class:`RobotDriver`."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

import numpy as np

from libcal import FloatArray
from schemas.motion import MoveReply, MoveRequest, RobotState, SweepReply, SweepRequest
from services.bus import Refused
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


def sweep(driver: RobotDriver, request: SweepRequest) -> SweepReply:
    """Sweep about the current pose (a :class:`~services.robot_adapter.driver.SweepingDriver`);
    the reply comes when back.

    Raises
    ------
    Refused
        A driver that cannot sweep (one without ``sweep``), amplitudes that leave the joint
        limits or do not match the joints, or a move under way; the RWS driver's
        :class:`~services.robot_adapter.abb.rws_client.ControllerError` when the controller is
        not ready or its module refuses.
    """
    sweep_fn = getattr(driver, "sweep", None)
    if sweep_fn is None:
        raise Refused(f"robot/sweep: the {type(driver).__name__} driver cannot sweep about a pose")
    started = float(sweep_fn(np.asarray(request.dq), request.duration_s))
    return SweepReply(
        request_id=request.request_id,
        state=read_state(driver),
        started=datetime.fromtimestamp(started, UTC),
        duration_s=request.duration_s,
    )
