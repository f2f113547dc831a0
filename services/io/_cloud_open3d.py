"""PLY and PCD point clouds through Open3D, with the checks Open3D does not make.

Open3D never raises on a bad file: an unparsable header gives an empty cloud, a truncated PLY
gives the declared number of points filled with whatever memory held, a non-numeric cell of an
ASCII PCD reads as 0, and the only trace is a log line. So the header is parsed here first and
the data checked against it (size of binary data, every cell of ASCII data), and the count
Open3D returns is compared with the header's. Open3D is imported on first use (it takes ~1 s).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from libcal import FloatArray
from services.io._cloud_text import parse_rows
from services.io._errors import DocumentError

Open3DFormat = Literal["ply", "pcd"]

#: Bytes of the PLY scalar types.
_PLY_SIZES = {
    "char": 1,
    "int8": 1,
    "uchar": 1,
    "uint8": 1,
    "short": 2,
    "int16": 2,
    "ushort": 2,
    "uint16": 2,
    "int": 4,
    "int32": 4,
    "uint": 4,
    "uint32": 4,
    "float": 4,
    "float32": 4,
    "double": 8,
    "float64": 8,
}

#: Files of an empty cloud, which Open3D refuses to write.
_EMPTY = {
    "ply": "ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty double x\n"
    "property double y\nproperty double z\nend_header\n",
    "pcd": "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\n"
    "TYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA binary\n",
}


@dataclass(frozen=True)
class _Layout:
    """Where a file's points are, as its header declares.

    ``skip`` is what precedes the points in the data (lines if ASCII, bytes if binary; None if
    unknown), ``row`` the bytes of one binary point (None if variable), ``columns`` the values of
    one ASCII point line, ``header_lines`` the header's length in lines.
    """

    encoding: str
    points: int
    data_start: int
    header_lines: int
    skip: int | None
    row: int | None
    columns: int


def _split_header(path: Path, data: bytes, end: bytes, what: str) -> tuple[list[str], int]:
    """Header lines up to and including the line starting with ``end``; and the data's offset."""
    lines: list[str] = []
    pos = 0
    while pos < len(data) and len(lines) < 200:
        nl = data.find(b"\n", pos)
        stop = len(data) if nl < 0 else nl + 1
        lines.append(data[pos:stop].decode("ascii", errors="replace").strip())
        pos = stop
        if lines[-1].startswith(end.decode()):
            return lines, pos
    raise DocumentError(path, f"not a {what} file: no header ending in a {end.decode()!r} line")


#: One PLY element of a header: its name, declared count and properties (name, bytes; None: a list).
_PlyElement = tuple[str, int, list[tuple[str, int | None]]]
#: Bytes of a list's count in binary PLY, by its type (``property list uchar int …``).
_LIST_COUNT = 1
#: The fewest characters of one ASCII value: a digit and its separator.
_ASCII_VALUE = 2
#: How far LZF (the compression of ``binary_compressed`` PCD) can expand its input: a 3-byte
#: back-reference stands for at most 264 bytes.
_LZF_MAX_RATIO = 88


def _ply_header(path: Path, data: bytes) -> tuple[str, list[_PlyElement], int, int]:
    """A PLY header's format, elements, data offset and length in lines."""
    if not data.startswith(b"ply"):
        raise DocumentError(path, "not a PLY file: it does not start with 'ply'")
    lines, start = _split_header(path, data, b"end_header", "PLY")
    encoding = ""
    elements: list[_PlyElement] = []
    for line in lines:
        w = line.split()
        if len(w) >= 2 and w[0] == "format":
            encoding = w[1]
        elif len(w) == 3 and w[0] == "element":
            if not w[2].isdigit():
                raise DocumentError(path, f"corrupt PLY header: {line!r}")
            elements.append((w[1], int(w[2]), []))
        elif len(w) >= 3 and w[0] == "property" and elements:
            elements[-1][2].append((w[-1], None if w[1] == "list" else _PLY_SIZES.get(w[1])))
    return encoding, elements, start, len(lines)


def _too_many(path: Path, field: str, count: int, what: str, need: int, have: int) -> DocumentError:
    return DocumentError(
        path,
        f"{field}: the header declares {count} {what}, which need at least {need} bytes of data; "
        f"the file holds {have}",
    )


def check_ply_counts(path: Path, data: bytes) -> None:
    """Refuse a PLY whose elements (vertices, faces, …) need more data than the file holds — before
    a reader allocates the declared count.

    Each element needs at least its fixed-size properties (binary) or two characters per value
    (ASCII) per entry; a list property at least its count.

    Raises
    ------
    DocumentError
        Not a PLY header, or an ``element <name> <count>`` line the data cannot hold (named).
    """
    encoding, elements, start, _ = _ply_header(path, data)
    have = len(data) - start
    need = 0
    for name, count, props in elements:
        if encoding == "ascii":
            row = _ASCII_VALUE * max(len(props), 1)
        else:
            row = sum(_LIST_COUNT if size is None else size for _, size in props)
        need += count * row
        if need > have:
            raise _too_many(path, f"element {name} {count}", count, f"{name} entries", need, have)


def _ply_layout(path: Path, data: bytes) -> _Layout:
    encoding, elements, start, header_lines = _ply_header(path, data)
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise DocumentError(path, "PLY without a vertex element: no points")
    k = names.index("vertex")
    _, count, props = elements[k]
    if not {"x", "y", "z"} <= {p[0] for p in props}:
        raise DocumentError(path, "PLY vertices without x, y, z properties")
    before = [(n, s) for _, n, ps in elements[:k] for _, s in ps]
    binary = encoding != "ascii"
    sizes = [s for _, s in props]
    row = None if None in sizes else sum(s for s in sizes if s is not None)
    if binary:
        skip = None if any(s is None for _, s in before) else sum(n * (s or 0) for n, s in before)
    else:
        skip = sum(e[1] for e in elements[:k])
    return _Layout(encoding, count, start, header_lines, skip, row, len(props))


def _pcd_layout(path: Path, data: bytes) -> _Layout:
    lines, start = _split_header(path, data, b"DATA", "PCD")
    fields: dict[str, list[str]] = {}
    for line in lines:
        w = line.split()
        if w and not w[0].startswith("#"):
            fields[w[0].upper()] = w[1:]
    try:
        names = fields["FIELDS"]
        sizes = [int(s) for s in fields.get("SIZE", [])]
        counts = [int(c) for c in fields.get("COUNT", ["1"] * len(names))]
        if "POINTS" in fields:
            points = int(fields["POINTS"][0])
        else:
            points = int(fields["WIDTH"][0]) * int(fields["HEIGHT"][0])
        encoding = fields["DATA"][0]
    except (KeyError, IndexError, ValueError) as exc:
        raise DocumentError(path, f"corrupt PCD header: missing or bad {exc}") from exc
    if not {"x", "y", "z"} <= set(names):
        raise DocumentError(path, "PCD without x, y, z fields")
    if len(sizes) != len(names) or len(counts) != len(names):
        raise DocumentError(path, "corrupt PCD header: FIELDS, SIZE and COUNT differ in length")
    row = sum(s * c for s, c in zip(sizes, counts, strict=True))
    return _Layout(encoding, points, start, len(lines), 0, row, sum(counts))


def _check_pcd_points(path: Path, data: bytes, layout: _Layout) -> None:
    """Refuse a PCD whose ``POINTS`` need more data than the file holds (LZF-compressed data may
    expand :data:`_LZF_MAX_RATIO` times)."""
    have = len(data) - layout.data_start
    if layout.encoding == "ascii":
        need = layout.points * _ASCII_VALUE * max(layout.columns, 1)
    else:
        ratio = _LZF_MAX_RATIO if "compressed" in layout.encoding else 1
        need = -(-layout.points * (layout.row or 0) // ratio)
    if need > have:
        raise _too_many(path, f"POINTS {layout.points}", layout.points, "points", need, have)


def _check_data(path: Path, kind: str, data: bytes, layout: _Layout) -> None:
    """The data section holds the points the header declares, every ASCII cell a finite number."""
    n = layout.points
    if n == 0:
        raise DocumentError(path, f"empty: the {kind} file holds no points")
    body = data[layout.data_start :]
    if layout.encoding == "ascii":
        lines = body.decode("utf-8", errors="replace").splitlines()
        skip = layout.skip or 0
        rows = lines[skip : skip + n]
        if len(rows) < n:
            raise DocumentError(
                path, f"truncated: the header declares {n} points, the file has {len(rows)} point lines"
            )
        first = layout.header_lines + skip + 1
        parse_rows(path, enumerate(rows, start=first), layout.columns, header=False)
    elif "compressed" not in layout.encoding and layout.row is not None and layout.skip is not None:
        need = layout.skip + n * layout.row
        if len(body) < need:
            raise DocumentError(
                path,
                f"truncated: the header declares {n} points ({need} bytes of data), the file has {len(body)}",
            )


def read_open3d(path: Path, fmt: Open3DFormat) -> FloatArray:
    """Points ``(N, 3)`` float64 of a PLY or PCD file, checked against its header.

    Raises
    ------
    DocumentError
        Not a PLY/PCD file, a corrupt header, no points, truncated data, a malformed ASCII cell
        (with its line), or fewer points than the header declares.
    """
    import open3d as o3d

    data = path.read_bytes()
    kind = fmt.upper()
    layout = _ply_layout(path, data) if fmt == "ply" else _pcd_layout(path, data)
    _check_data(path, kind, data, layout)
    # What _check_data cannot measure: every PLY element, compressed PCD data.
    if fmt == "ply":
        check_ply_counts(path, data)
    else:
        _check_pcd_points(path, data, layout)
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        cloud = o3d.io.read_point_cloud(path, format=fmt)
    points = np.asarray(cloud.points, dtype=np.float64)
    if len(points) != layout.points:
        raise DocumentError(
            path, f"corrupt {kind}: the header declares {layout.points} points, {len(points)} could be read"
        )
    return points


def write_open3d(path: Path, points: FloatArray, fmt: Open3DFormat) -> None:
    """Write ``points`` ``(N, 3)`` to ``path`` (named ``*.ply`` / ``*.pcd``) as binary PLY or PCD.

    PLY keeps float64; Open3D writes PCD as float32 (about 0.03 µm at 500 mm). An empty cloud,
    which Open3D refuses, is written as a header declaring no points.
    """
    import open3d as o3d

    if len(points) == 0:
        path.write_text(_EMPTY[fmt], encoding="ascii")
        return
    # Open3D takes only writeable arrays; scanner clouds are read-only.
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(points, dtype=np.float64)))
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        written = o3d.io.write_point_cloud(path, cloud, write_ascii=False, compressed=False)
    if not written:
        raise OSError(f"{path}: Open3D could not write the {fmt.upper()} file")
