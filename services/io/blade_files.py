"""Blade files: CAD meshes (STL, PLY, OBJ via Open3D), grinding paths (CSV, JSON), path outputs.

Meshes are in mm in the blade's CAD frame {W}; a file in metres (or ×1000 off) is refused with
that said (:class:`libcal.blade.Mesh` checks). A path file holds, per waypoint, the contact point
and outward normal in {W} (mm), the strip axis, the feed (mm/s), the strip index and the side
(+1 suction, −1 pressure, 0 unknown). Every reader raises :class:`DocumentError` naming the file
and the problem; writes are atomic.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import open3d as o3d

from libcal.blade import GrindingPath, Mesh, contact_frames
from libcal.kinematics import RobotModel
from libcal.path import JointPath, path_to_csv, path_to_dict, rapid_module
from services.io._errors import DocumentError
from services.io._files import format_json, read_json, write_text

MESH_SUFFIXES = (".stl", ".ply", ".obj")
PATH_COLUMNS = ("x", "y", "z", "nx", "ny", "nz", "ax", "ay", "az", "feed", "strip", "side")


def _mesh_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise DocumentError(
            path, f"unknown mesh format {path.suffix!r}; use one of {', '.join(MESH_SUFFIXES)}"
        )
    return suffix


def read_mesh(path: Path) -> Mesh:
    """Load a triangle mesh (mm, {W}); coincident vertices (STL stores them per face) are merged."""
    _mesh_suffix(path)
    if not path.is_file():
        raise DocumentError(path, "no such file")
    mesh = o3d.io.read_triangle_mesh(path)
    mesh.remove_duplicated_vertices()
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.triangles, dtype=np.int64)
    if len(v) == 0 or len(f) == 0:
        raise DocumentError(path, "no triangles in the file (empty, or not a mesh)")
    try:
        return Mesh(v, f)
    except ValueError as exc:
        raise DocumentError(path, str(exc)) from exc


def write_mesh(path: Path, mesh: Mesh) -> None:
    """Write ``mesh`` as STL, PLY or OBJ (by suffix), atomically."""
    suffix = _mesh_suffix(path)
    out = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices.copy()),
        o3d.utility.Vector3iVector(mesh.faces.astype(np.int32)),
    )
    out.compute_triangle_normals()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=suffix)
    os.close(fd)
    try:
        if not o3d.io.write_triangle_mesh(Path(tmp), out, write_ascii=False):
            raise DocumentError(path, "Open3D could not write the mesh")
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _path_from_table(path: Path, table: np.ndarray) -> GrindingPath:
    try:
        T = contact_frames(table[:, 0:3], table[:, 3:6], table[:, 6:9])
        return GrindingPath(T, table[:, 9], table[:, 10].astype(np.int64), table[:, 11].astype(np.int64))
    except ValueError as exc:
        raise DocumentError(path, str(exc)) from exc


def _path_table(grinding_path: GrindingPath) -> np.ndarray:
    T = grinding_path.T_W_P
    return np.column_stack(
        [T[:, :3, 3], T[:, :3, 2], T[:, :3, 0], grinding_path.feed, grinding_path.strip, grinding_path.side]
    )


def read_path(path: Path) -> GrindingPath:
    """Load a grinding path from CSV (header :data:`PATH_COLUMNS`) or JSON (``{"waypoints": [...]}``)."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        doc = read_json(path)
        rows = doc.get("waypoints") if isinstance(doc, dict) else None
        if not isinstance(rows, list) or not rows:
            raise DocumentError(path, "waypoints: expected a non-empty list")
        table = np.zeros((len(rows), len(PATH_COLUMNS)))
        for i, row in enumerate(rows):
            try:
                table[i, :9] = [*row["point_W_mm"], *row["normal_W"], *row["axis_W"]]
                table[i, 9:] = [row["feed_mm_s"], row["strip"], row.get("side", 0)]
            except (KeyError, TypeError, ValueError) as exc:
                raise DocumentError(
                    path, f"waypoints[{i}]: {exc!r} (need point_W_mm, normal_W, axis_W, feed_mm_s, strip)"
                ) from exc
        return _path_from_table(path, table)
    if suffix == ".csv":
        if not path.is_file():
            raise DocumentError(path, "no such file")
        reader = csv.DictReader(io.StringIO(path.read_text(encoding="utf-8")))
        missing = [c for c in PATH_COLUMNS[:-1] if c not in (reader.fieldnames or [])]
        if missing:
            raise DocumentError(path, f"missing columns {missing}; need {', '.join(PATH_COLUMNS)}")
        rows_csv = list(reader)
        if not rows_csv:
            raise DocumentError(path, "no waypoints")
        try:
            table = np.array([[float(r.get(c) or 0.0) for c in PATH_COLUMNS] for r in rows_csv])
        except ValueError as exc:
            raise DocumentError(path, f"not a number: {exc}") from exc
        return _path_from_table(path, table)
    raise DocumentError(path, f"unknown path format {path.suffix!r}; use .csv or .json")


def write_path(path: Path, grinding_path: GrindingPath) -> None:
    """Write a grinding path as CSV or JSON (by suffix), atomically; :func:`read_path` reads it back."""
    table = _path_table(grinding_path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        lines = [",".join(PATH_COLUMNS)]
        lines += [",".join(f"{v:.9g}" for v in row[:10]) + f",{int(row[10])},{int(row[11])}" for row in table]
        write_text(path, "\n".join(lines) + "\n")
    elif suffix == ".json":
        doc: dict[str, Any] = {
            "units": {"length": "mm", "speed": "mm/s"},
            "frame": "W",
            "waypoints": [
                {
                    "point_W_mm": row[0:3].tolist(),
                    "normal_W": row[3:6].tolist(),
                    "axis_W": row[6:9].tolist(),
                    "feed_mm_s": float(row[9]),
                    "strip": int(row[10]),
                    "side": int(row[11]),
                }
                for row in table
            ],
        }
        write_text(path, format_json(doc) + "\n")
    else:
        raise DocumentError(path, f"unknown path format {path.suffix!r}; use .csv or .json")


def write_joint_path(
    path: Path,
    grinding_path: GrindingPath,
    plan: JointPath,
    *,
    mode: str = "joints",
    nominal: RobotModel | None = None,
) -> None:
    """Write the planned path as JSON, CSV or an ABB RAPID module (``.mod``), by suffix, atomically.

    ``mode`` and ``nominal`` as in :func:`libcal.path.rapid_module` (RAPID only).
    """
    suffix = path.suffix.lower()
    if suffix == ".json":
        write_text(path, format_json(path_to_dict(grinding_path, plan)) + "\n")
    elif suffix == ".csv":
        write_text(path, path_to_csv(grinding_path, plan))
    elif suffix in (".mod", ".modx"):
        name = "".join(ch if ch.isalnum() else "_" for ch in path.stem)
        name = name if name[:1].isalpha() else f"m_{name}"
        try:
            write_text(path, rapid_module(grinding_path, plan, mode=mode, nominal=nominal, module_name=name))
        except ValueError as exc:
            raise DocumentError(path, str(exc)) from exc
    else:
        raise DocumentError(path, f"unknown output format {path.suffix!r}; use .json, .csv or .mod")
