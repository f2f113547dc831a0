"""Point clouds as text tables: one point a line, located errors for every malformed cell."""

from __future__ import annotations

import io
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from libcal import FloatArray
from services.io._errors import DocumentError


def _cells(line: str) -> list[str]:
    """The cells of one data line: comma-separated if it has a comma, else whitespace-separated."""
    if "," in line:
        return [c.strip() for c in line.split(",")]
    return line.split()


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def parse_rows(path: Path, lines: Iterable[tuple[int, str]], columns: int, *, header: bool) -> FloatArray:
    """The numbers of numbered text ``lines`` as an ``(M, columns)`` float64 array.

    ``#`` starts a comment (whole line or the rest of it); blank lines are skipped. With
    ``header``, a first data line none of whose cells is a number is taken as column names.

    Raises
    ------
    DocumentError
        On ``path``, naming the line: a wrong number of columns, a cell that is not a number, or
        one that is NaN or infinite.
    """
    rows: list[list[float]] = []
    for number, raw in lines:
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = _cells(line)
        if header and not rows and not any(_is_number(c) for c in cells):
            header = False
            continue
        header = False
        if len(cells) != columns:
            plural = "s" * (len(cells) != 1)
            raise DocumentError(path, f"line {number}: {len(cells)} column{plural}, expected {columns}")
        try:
            values = [float(c) for c in cells]
        except ValueError:
            bad = next(c for c in cells if not _is_number(c))
            raise DocumentError(path, f"line {number}: {bad!r} is not a number") from None
        if not all(np.isfinite(values)):
            bad = next(c for c, v in zip(cells, values, strict=True) if not np.isfinite(v))
            raise DocumentError(path, f"line {number}: {bad!r} is not a finite number (NaN or inf)")
        rows.append(values)
    return np.array(rows, dtype=np.float64).reshape(-1, columns)


def read_text_cloud(path: Path) -> FloatArray:
    """Points ``(N, 3)`` mm of a CSV/XYZ text file: ``x y z`` or ``x,y,z`` a line.

    An optional header line (``x,y,z``) and ``#`` comments are allowed.

    Raises
    ------
    DocumentError
        The file cannot be read as UTF-8 text, or a line is malformed (see :func:`parse_rows`).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise DocumentError(path, f"not a text point cloud (not UTF-8: {exc.reason})") from exc
    return parse_rows(path, enumerate(text.splitlines(), start=1), 3, header=True)


def text_cloud(points: FloatArray, separator: str) -> str:
    """``points`` ``(N, 3)`` mm as text, one point a line, exact round trip (``%.17g``).

    ``separator`` ``","`` gives CSV with an ``x,y,z`` header line, ``" "`` XYZ with a comment line.
    """
    out = io.StringIO()
    out.write("x,y,z\n" if separator == "," else "# x y z, mm\n")
    np.savetxt(out, points, fmt="%.17g", delimiter=separator)
    return out.getvalue()
