"""Shared pydantic configuration of the contracts: frozen models, and documents with a schema id.

File and REST documents forbid unknown fields, so a misspelt key is an error rather than a value
silently ignored. Every top-level document carries a versioned ``schema_id``; a breaking change is
a new version.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    """A frozen model that rejects unknown fields (files and REST bodies)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


def _require_schema_id(schema: dict[str, Any]) -> None:
    """List ``schema_id`` as required in the JSON Schema: files must say what they are.

    In Python the field has its (only possible) value as default, so documents are built without
    repeating it; a file without it is refused by the loaders in ``services.io``.
    """
    required = schema.setdefault("required", [])
    if "schema_id" not in required:
        required.insert(0, "schema_id")


class Document(StrictModel):
    """A top-level document (a file or a REST body) with a versioned ``schema_id`` field.

    Subclasses declare ``schema_id: Literal["grindcell.<name>/<version>"]`` with that value as
    default.
    """

    model_config = ConfigDict(json_schema_extra=_require_schema_id)

    @classmethod
    def schema_id_value(cls) -> str:
        """The ``schema_id`` every document of this class carries."""
        return str(cls.model_fields["schema_id"].default)
