"""Bus-message base types: frozen, versioned, tolerant of unknown fields; arrays; error replies.

Bus readers ignore unknown fields (a newer sender may add optional ones), unlike files and REST
bodies, which forbid them. A message whose ``schema_id`` differs from the expected one is refused:
a breaking change is a new version.
"""

from __future__ import annotations

from typing import Final, Literal

from pydantic import BaseModel, ConfigDict, Field, NonNegativeInt

from schemas._base import _require_schema_id

ERROR_SCHEMA_ID: Final = "grindcell.bus-error/1"

#: The array element types a frame may carry: little-endian float32 (points), float64 (poses),
#: int64 (indices: the pose of each point, mesh faces, strip numbers).
ArrayDtype = Literal["<f4", "<f8", "<i8"]

ErrorCode = Literal["bad-request", "refused", "unavailable", "timeout", "cancelled", "internal"]


class BusMessage(BaseModel):
    """A frozen bus message with a versioned ``schema_id``; unknown fields are ignored.

    Subclasses declare ``schema_id: Literal["grindcell.<name>/<version>"]`` with that value as
    default.
    """

    model_config = ConfigDict(
        frozen=True, extra="ignore", allow_inf_nan=False, json_schema_extra=_require_schema_id
    )

    @classmethod
    def schema_id_value(cls) -> str:
        """The ``schema_id`` every message of this class carries."""
        return str(cls.model_fields["schema_id"].default)


class ArrayHeader(BaseModel):
    """One binary array of a frame: name, element type, shape and checksum of its raw bytes.

    The checksum's algorithm is named once in the frame header (``checksum``, e.g. ``xxh3-128``):
    a fast non-cryptographic hash that catches corruption, not tampering.
    """

    model_config = ConfigDict(frozen=True, extra="ignore")

    name: str = Field(min_length=1, description="E.g. 'points'.")
    dtype: ArrayDtype = Field(description="NumPy dtype string, little-endian.")
    shape: tuple[NonNegativeInt, ...] = Field(description="C-order shape, e.g. (M, 3).")
    checksum: str = Field(pattern=r"^[0-9a-f]{16,64}$", description="Hex digest of the raw bytes.")


class ErrorReply(BusMessage):
    """Why a request was not served: sent as the query's error reply."""

    schema_id: Literal["grindcell.bus-error/1"] = ERROR_SCHEMA_ID
    code: ErrorCode = Field(
        description="bad-request: malformed or wrong version; refused: valid but not allowed."
    )
    message: str = Field(description="A sentence naming what was wrong.")
    request_id: str | None = Field(default=None, description="The request's id, where it could be read.")
