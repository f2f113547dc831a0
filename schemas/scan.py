"""Scanner messages: a scan request, and the reply that carries the point cloud as binary."""

from __future__ import annotations

from typing import Final, Literal

from pydantic import AwareDatetime, Field, PositiveFloat

from schemas.bus import BusMessage

SCAN_REQUEST_SCHEMA_ID: Final = "grindcell.scan-request/1"
SCAN_REPLY_SCHEMA_ID: Final = "grindcell.scan-reply/1"

#: What a simulated robot holds in front of the scanner.
ScanTarget = Literal["sphere", "blade"]


class ScanRequest(BusMessage):
    """Take one scan of what the robot holds now."""

    schema_id: Literal["grindcell.scan-request/1"] = SCAN_REQUEST_SCHEMA_ID
    request_id: str = Field(min_length=1)
    pitch_scale: PositiveFloat | None = Field(
        default=None, description="Simulated scanners: lateral pitch multiplier (coarser > 1)."
    )
    target: ScanTarget = Field(
        default="sphere",
        description=(
            "Simulated scanners: what the simulated robot holds — the criterion sphere (calibration) "
            "or the clamped blade (registration). A real scanner sees what is there and ignores it."
        ),
    )


class ScanReply(BusMessage):
    """One scan: the frame's ``points`` array is (M, 3) little-endian float32, mm, in ``frame``."""

    schema_id: Literal["grindcell.scan-reply/1"] = SCAN_REPLY_SCHEMA_ID
    request_id: str
    frame: Literal["S"] = Field(default="S", description="The points are in the scanner frame {S}.")
    units: Literal["mm"] = "mm"
    source: str = Field(description="Which scanner produced it, e.g. 'simulated:sphere', 'replay:<file>'.")
    acquired: AwareDatetime
