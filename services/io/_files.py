"""JSON files: reading with located syntax errors, atomic writing, canonical digests."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from services.io._errors import DocumentError


def read_json(path: Path) -> Any:
    """Parse the JSON file ``path``; a missing file or bad syntax raises :class:`DocumentError`."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise DocumentError(path, "no such file") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise DocumentError(path, f"cannot be read ({exc})") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DocumentError(
            path, f"not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from exc


def format_json(data: Any, indent: str = "") -> str:
    """Indented JSON (two spaces) with every list of plain numbers kept on one line.

    Joint readings, vectors and matrix rows stay readable: a 4×4 transform takes four lines.
    """
    inner = indent + "  "
    if isinstance(data, dict) and data:
        items = [f"{inner}{json.dumps(k)}: {format_json(v, inner)}" for k, v in data.items()]
        return "{\n" + ",\n".join(items) + f"\n{indent}}}"
    if isinstance(data, list) and data and not all(_is_number(x) for x in data):
        items = [f"{inner}{format_json(v, inner)}" for v in data]
        return "[\n" + ",\n".join(items) + f"\n{indent}]"
    return json.dumps(data, ensure_ascii=False, allow_nan=False, separators=(", ", ": "))


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON (:func:`format_json`) to ``path`` atomically.

    A temporary file in the same directory is written, synced and moved over ``path`` with
    ``os.replace``: readers see the old file or the complete new one, never a partial write.
    Parent directories are created; the file gets the usual permissions (0666 minus the umask).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    text = format_json(data) + "\n"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def canonical_sha256(data: Any) -> str:
    """SHA-256 (hex) of ``data``'s canonical JSON: sorted keys, no whitespace, UTF-8.

    Independent of the file's formatting and key order, so re-indenting a dataset keeps its digest.
    """
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
