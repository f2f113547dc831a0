"""Point-cloud files: PLY and PCD (Open3D), E57 (pye57), NPY, CSV/XYZ text ↔ ``(N, 3)`` float64
arrays, mm.

The format is the file's suffix: ``.ply``, ``.pcd``, ``.e57`` (metres in the file; every scan in
the file's frame, :mod:`services.io._cloud_e57`), ``.npy``, ``.csv`` (``x,y,z``), ``.xyz`` or
``.txt`` (``x y z``; text readers take either separator, an optional header line and ``#``
comments). Every reader returns a finite, non-empty cloud or raises :class:`DocumentError`
naming the file and the problem; writes are atomic (a synced temporary file moved into place).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from libcal import FloatArray
from services.io._cloud_e57 import read_e57, write_e57
from services.io._cloud_open3d import read_open3d, write_open3d
from services.io._cloud_text import read_text_cloud, text_cloud
from services.io._errors import DocumentError

CloudFormat = Literal["ply", "pcd", "e57", "npy", "xyz"]
#: The formats ``grindcell simulate --cloud-format`` writes (also the suffixes).
CLOUD_FORMATS: tuple[CloudFormat, ...] = get_args(CloudFormat)
#: Every suffix the readers and writers know.
CLOUD_SUFFIXES = (".ply", ".pcd", ".e57", ".npy", ".xyz", ".csv", ".txt")


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise DocumentError(
            path, f"unknown point-cloud format {path.suffix!r}; use one of {', '.join(CLOUD_SUFFIXES)}"
        )
    return suffix


def _read_npy(path: Path) -> FloatArray:
    with path.open("rb") as fh:
        if fh.read(6) != b"\x93NUMPY":
            raise DocumentError(path, "not an NPY file: it does not start with the NPY magic")
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise DocumentError(path, f"not a readable NPY file ({exc})") from exc
    if array.ndim != 2 or array.shape[1] != 3 or array.dtype.kind not in "fiu":
        raise DocumentError(
            path, f"expected an (N, 3) array of numbers, got shape {array.shape} of {array.dtype}"
        )
    return np.asarray(array, dtype=np.float64)


def read_cloud(path: Path) -> FloatArray:
    """The points ``(N, 3)`` float64, mm, of the point-cloud file ``path`` (format by suffix).

    Raises
    ------
    DocumentError
        Naming ``path`` and the problem: no such file, an unknown suffix, an unreadable or corrupt
        file (bad header, truncated data, wrong shape), a wrong column count or a non-numeric cell
        (with its line number), a NaN or infinite coordinate, or no points at all.
    """
    suffix = _suffix(path)
    if not path.is_file():
        raise DocumentError(path, "no such file")
    try:
        if suffix in (".ply", ".pcd"):
            points = read_open3d(path, "ply" if suffix == ".ply" else "pcd")
        elif suffix == ".e57":
            points = read_e57(path)
        elif suffix == ".npy":
            points = _read_npy(path)
        else:
            points = read_text_cloud(path)
    except OSError as exc:
        raise DocumentError(path, f"cannot be read ({exc})") from exc
    if len(points) == 0:
        raise DocumentError(path, "empty: the file holds no points")
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise DocumentError(
            path,
            f"point {i}: {points[i].tolist()} is not finite (NaN or inf); "
            f"{np.count_nonzero(~finite)} of {len(points)} points are not",
        )
    return points


def _replace(path: Path, write: Callable[[Path], object]) -> None:
    """Run ``write`` on a temporary file beside ``path`` (same suffix), sync it, move it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        with tmp.open("rb+") as fh:
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def write_cloud(path: Path, points: Any) -> None:
    """Write ``points`` ``(N, 3)`` mm to ``path`` atomically, in the format of its suffix.

    PLY (binary), NPY and text keep every float64 bit; PCD is float32 (Open3D's writer); E57 is
    float32 about the cloud's centroid (~1e-5 mm on a sphere's scan). Clouds the readers reject
    are written as they are (empty, or with NaN or inf points) — except in E57, which cannot
    hold them: a scanner's bad scan is kept, and refused when it is read.

    Raises
    ------
    ValueError
        ``points`` is not ``(N, 3)``, the suffix is unknown, or an empty or non-finite cloud is
        to be written as E57.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points: expected shape (N, 3), got {p.shape}")
    try:
        suffix = _suffix(path)
    except DocumentError as exc:
        raise ValueError(str(exc)) from exc
    if suffix in (".ply", ".pcd"):
        _replace(path, lambda tmp: write_open3d(tmp, p, "ply" if suffix == ".ply" else "pcd"))
    elif suffix == ".e57":
        _replace(path, lambda tmp: write_e57(tmp, p))
    elif suffix == ".npy":
        _replace(path, lambda tmp: np.save(tmp, p, allow_pickle=False))
    else:
        text = text_cloud(p, "," if suffix == ".csv" else " ")
        _replace(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
