"""Errors about files that a user can act on: which file, which field, what is wrong."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from pydantic import ValidationError


class DocumentError(Exception):
    """A file that cannot be used; ``str()`` is one line: ``<file>: <field>: <problem>``."""

    def __init__(self, path: Path, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem


def format_location(loc: Sequence[int | str]) -> str:
    """A pydantic error location as a field path.

    ``('observations', 3, 'q')`` becomes ``observations[3].q``.
    """
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def describe_validation_error(exc: ValidationError) -> str:
    """The first problem of ``exc`` as ``<field path>: <problem>``, and how many more there are.

    A model-level check already names its field in its message, so only its message is used.
    """
    errors = exc.errors(include_url=False)
    first = errors[0]
    if first["type"] == "value_error":
        problem = str(first.get("ctx", {}).get("error", first["msg"]))
    else:
        problem = first["msg"]
    where = format_location(first["loc"])
    text = f"{where}: {problem}" if where else problem
    if len(errors) > 1:
        text += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
    return text


@contextmanager
def about_file(path: Path) -> Iterator[None]:
    """Turn a ``ValueError`` raised inside the block into a :class:`DocumentError` on ``path``."""
    try:
        yield
    except DocumentError:
        raise
    except ValueError as exc:
        raise DocumentError(path, str(exc)) from exc
