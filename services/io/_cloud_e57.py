"""E57 point clouds (ASTM E2807, the format metrology scanners export) through pye57 / libE57Format.

E57 stores metres; grindcell's clouds are mm, converted here. A file may hold several scans,
each with its pose in the file's frame: the reader returns all of them in that frame,
concatenated in file order, cartesian or spherical, without the points the file itself flags as
invalid (``cartesianInvalidState`` / ``sphericalInvalidState`` ≠ 0: no measurement). The writer
stores one scan in single precision (libE57's default, as pye57 writes it) relative to the
cloud's centroid, which goes into the scan's pose in double precision: a 60 mm sphere's scan
keeps its points to ~1e-5 mm wherever it sits. pye57 is imported on first use.

Before a scan is read, the number of points its header declares is checked against the file's
size (a point takes at least one byte of the file in any scan worth reading): libE57 would
otherwise allocate the declared count — a 16 KiB file declaring 10⁹ points asked for 7.5 GiB per
coordinate.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from libcal import FloatArray
from services.io._errors import DocumentError

#: The first bytes of every E57 file (its signature, ASTM E2807 §8).
E57_SIGNATURE = b"ASTM-E57"


def read_e57(path: Path) -> FloatArray:
    """The points ``(N, 3)`` float64 mm of every scan of the E57 file ``path``, in the file's frame.

    Raises
    ------
    DocumentError
        If the file does not start with the E57 signature, libE57 cannot read it, or it holds no
        scan.
    """
    with path.open("rb") as fh:
        if fh.read(8) != E57_SIGNATURE:
            raise DocumentError(path, "not an E57 file: it does not start with 'ASTM-E57'")
    import pye57

    try:
        e57 = pye57.E57(str(path))
        try:
            if e57.scan_count == 0:
                raise DocumentError(path, "empty: the file holds no scan")
            size = path.stat().st_size
            for i in range(e57.scan_count):
                declared = e57.get_header(i).point_count
                if declared > size:
                    raise DocumentError(
                        path,
                        f"data3D[{i}]: the header declares {declared} points; the file's {size} bytes "
                        "cannot hold them (truncated or corrupt)",
                    )
            parts = []
            for i in range(e57.scan_count):
                scan = e57.read_scan(i, transform=True, ignore_missing_fields=True)
                parts.append(np.column_stack([scan["cartesianX"], scan["cartesianY"], scan["cartesianZ"]]))
        finally:
            e57.close()
    except pye57.libe57.E57Exception as exc:
        raise DocumentError(path, f"not a readable E57 file ({str(exc).splitlines()[0]})") from None
    return np.asarray(np.concatenate(parts, axis=0), dtype=np.float64) * 1000.0


def write_e57(path: Path, points: FloatArray, *, name: str = "grindcell scan") -> None:
    """Write ``points`` ``(N, 3)`` mm as one E57 scan to ``path`` (not atomic: see ``write_cloud``).

    Raises
    ------
    ValueError
        If the cloud is empty or has a NaN or infinite coordinate: E57 has no place for them (a
        point without a measurement is flagged invalid in E57, not written as NaN).
    """
    if len(points) == 0:
        raise ValueError("points: E57 cannot store an empty scan")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"points: point {i} is not finite (NaN or inf); E57 cannot store it")
    import pye57

    metres = points / 1000.0
    centre = metres.mean(axis=0)
    local = metres - centre
    data: dict[str, Any] = {"cartesianX": local[:, 0], "cartesianY": local[:, 1], "cartesianZ": local[:, 2]}
    e57 = pye57.E57(str(path), mode="w")
    try:
        e57.write_scan_raw(data, name=name, rotation=np.array([1.0, 0.0, 0.0, 0.0]), translation=centre)
    finally:
        e57.close()
