"""Lifecycle-store contracts: which stored calibration of a cell is active, and each activation."""

from __future__ import annotations

from typing import Final, Literal

from pydantic import AwareDatetime, Field, PositiveInt

from schemas._base import Document

ACTIVATION_SCHEMA_ID: Final = "grindcell.activation/1"

#: A cell identifier: a safe directory name.
CELL_ID_PATTERN: Final = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$"


class Activation(Document):
    """One activation of a stored calibration; the cell's ``active.json`` is the latest one."""

    schema_id: Literal["grindcell.activation/1"] = ACTIVATION_SCHEMA_ID
    cell_id: str = Field(pattern=CELL_ID_PATTERN)
    sequence: PositiveInt = Field(description="1 for the cell's first activation, then 2, 3, ….")
    version: PositiveInt = Field(description="The calibration version made active.")
    file: str = Field(description="Its file, relative to the cell's directory.")
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$", description="Content digest of that calibration.")
    accepted: bool | None = Field(
        description="The verdict recorded in the calibration; null: it was never verified."
    )
    forced: bool = Field(description="Activated with --force despite a missing or failed verdict.")
    previous_version: PositiveInt | None = Field(description="The version active before; null: none.")
    activated: AwareDatetime
