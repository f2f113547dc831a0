"""Path-transformer messages: blade registration and grinding-path transformation (seed eq. 1)."""

from __future__ import annotations

from typing import Final, Literal

from pydantic import Field, FiniteFloat, NonNegativeFloat, NonNegativeInt

from schemas.bus import BusMessage
from schemas.geometry import Transform

PATH_REQUEST_SCHEMA_ID: Final = "grindcell.path-transform-request/1"
PATH_REPLY_SCHEMA_ID: Final = "grindcell.path-transform-reply/1"


class PathTransformRequest(BusMessage):
    """Register a blade scan and turn a path into robot targets.

    The frame carries ``points`` (M, 3) float32, the blade scan in {S} mm taken at joint readings
    ``q``, and ``T_W_P`` (K, 4, 4) float64, the path's contact frames in the CAD frame {W}.
    """

    schema_id: Literal["grindcell.path-transform-request/1"] = PATH_REQUEST_SCHEMA_ID
    request_id: str = Field(min_length=1)
    q: tuple[FiniteFloat, ...] = Field(min_length=1, description="Joint readings at the scan, rad.")
    blade: str = Field(description="Name of the blade model to register against.")
    T_B_T: Transform = Field(description="The tool (belt contact) frame {T} in {B}, mm.")


class PathTransformReply(BusMessage):
    """The registration ``T_E_W`` and, in the frame's ``T_B_E`` (K, 4, 4) float64, the targets."""

    schema_id: Literal["grindcell.path-transform-reply/1"] = PATH_REPLY_SCHEMA_ID
    request_id: str
    T_E_W: Transform = Field(description="CAD frame {W} in the flange frame {E}, mm.")
    rms: NonNegativeFloat = Field(description="Registration residual RMS, mm.")
    inliers: NonNegativeInt
    calibration: str = Field(description="Which calibration mapped the scan into {E}.")
