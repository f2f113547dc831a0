"""Typed documents on disk: read, check the schema id, validate; save atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

from pydantic import ValidationError

from schemas._base import Document
from services.io._errors import DocumentError, describe_validation_error
from services.io._files import canonical_sha256, create_json, read_json, write_json

D = TypeVar("D", bound=Document)


def read_document(path: Path, cls: type[D]) -> tuple[D, str]:
    """Load ``path`` as a ``cls`` document; returns it and the SHA-256 of its canonical JSON.

    Raises
    ------
    DocumentError
        Naming the file, the field path and the problem: no such file, bad JSON, a document of
        another kind or version, or a field that fails validation.
    """
    data = read_json(path)
    expected = cls.schema_id_value()
    if not isinstance(data, dict):
        raise DocumentError(path, f"expected a JSON object (a {expected} document)")
    found = data.get("schema_id")
    if found is None:
        raise DocumentError(path, f"schema_id: missing; expected {expected!r}")
    if found != expected:
        raise DocumentError(path, f"schema_id: this is a {found!r} document; expected {expected!r}")
    try:
        document = cls.model_validate(data)
    except ValidationError as exc:
        raise DocumentError(path, describe_validation_error(exc)) from exc
    return document, canonical_sha256(data)


def load_document(path: Path, cls: type[D]) -> D:
    """Load ``path`` as a ``cls`` document (see :func:`read_document`)."""
    return read_document(path, cls)[0]


def document_data(document: Document) -> dict[str, Any]:
    """``document`` as the JSON data its file holds.

    ``schema_id`` comes first; optional fields that were never given are left out rather than
    written as null (a field given as None, such as a parameter's ``std``, stays null).
    """
    return {
        "schema_id": document.schema_id_value(),
        **document.model_dump(mode="json", exclude_unset=True),
    }


def save_document(path: Path, document: Document) -> str:
    """Write ``document`` (:func:`document_data`) to ``path`` atomically; returns the SHA-256 of its
    canonical JSON."""
    data = document_data(document)
    write_json(path, data)
    return canonical_sha256(data)


def create_document(path: Path, document: Document) -> str:
    """Write ``document`` to a new file ``path`` atomically; returns its canonical SHA-256.

    Raises
    ------
    FileExistsError
        ``path`` exists; nothing was changed.
    """
    data = document_data(document)
    create_json(path, data)
    return canonical_sha256(data)
