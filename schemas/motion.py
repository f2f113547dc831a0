"""Robot-adapter messages: the robot's state, joint-target moves, and sweeps about a pose."""

from __future__ import annotations

from typing import Final, Literal

from pydantic import AwareDatetime, Field, FiniteFloat, NonNegativeFloat, PositiveFloat

from schemas.bus import BusMessage
from schemas.geometry import Transform

STATE_REQUEST_SCHEMA_ID: Final = "grindcell.robot-state-request/1"
ROBOT_STATE_SCHEMA_ID: Final = "grindcell.robot-state/1"
MOVE_REQUEST_SCHEMA_ID: Final = "grindcell.move-request/1"
MOVE_REPLY_SCHEMA_ID: Final = "grindcell.move-reply/1"
SWEEP_REQUEST_SCHEMA_ID: Final = "grindcell.sweep-request/1"
SWEEP_REPLY_SCHEMA_ID: Final = "grindcell.sweep-reply/1"


class StateRequest(BusMessage):
    """Ask where the robot is."""

    schema_id: Literal["grindcell.robot-state-request/1"] = STATE_REQUEST_SCHEMA_ID
    request_id: str = Field(min_length=1)


class RobotState(BusMessage):
    """What the controller reports: joint readings and its nominal flange pose at them."""

    schema_id: Literal["grindcell.robot-state/1"] = ROBOT_STATE_SCHEMA_ID
    q: tuple[FiniteFloat, ...] = Field(min_length=1, description="Joint readings q_1..q_n, rad.")
    T_B_E: Transform = Field(description="The controller's nominal flange pose in {B} at q, mm.")
    moving: bool = Field(default=False, description="True while a move is under way.")
    stamp: AwareDatetime = Field(description="When the readings were taken.")
    simulated_T_B_E: Transform | None = Field(
        default=None,
        description=(
            "Simulated robots only: the true flange pose in {B} (DH errors and repeatability "
            "scatter included), which a simulated scanner needs to see what the robot holds. "
            "A real controller leaves it null."
        ),
    )


class MoveRequest(BusMessage):
    """Move to joint targets; the reply comes when the robot has settled there."""

    schema_id: Literal["grindcell.move-request/1"] = MOVE_REQUEST_SCHEMA_ID
    request_id: str = Field(min_length=1)
    q: tuple[FiniteFloat, ...] = Field(min_length=1, description="Joint targets, rad.")
    speed: PositiveFloat | None = Field(
        default=None, description="Joint speed, rad/s; absent: the adapter's default."
    )


class MoveReply(BusMessage):
    """A finished move: where the robot reports it is, and how long the move took."""

    schema_id: Literal["grindcell.move-reply/1"] = MOVE_REPLY_SCHEMA_ID
    request_id: str
    state: RobotState
    duration_s: NonNegativeFloat


class SweepRequest(BusMessage):
    """Sweep the joints about where the robot stands, forward and back, once:
    ``q(t) = q_ref + sin(2π t / duration_s) · dq`` for ``0 ≤ t ≤ duration_s``; the reply comes
    when the robot is back at ``q_ref``. A line profiler records while the part crosses its laser."""

    schema_id: Literal["grindcell.sweep-request/1"] = SWEEP_REQUEST_SCHEMA_ID
    request_id: str = Field(min_length=1)
    dq: tuple[FiniteFloat, ...] = Field(min_length=1, description="Amplitude per joint, rad.")
    duration_s: PositiveFloat = Field(description="The whole sweep, forward and back, s.")


class SweepReply(BusMessage):
    """A finished sweep: where it started and ended (``state``) and when it ran (wall clock)."""

    schema_id: Literal["grindcell.sweep-reply/1"] = SWEEP_REPLY_SCHEMA_ID
    request_id: str
    state: RobotState
    started: AwareDatetime = Field(description="When the sweep began (t = 0).")
    duration_s: PositiveFloat
