"""Blade files: CAD meshes (STL, PLY, OBJ via Open3D), grinding paths (CSV, JSON), blade scans
(NPZ), registrations and check views (``schemas.blade`` documents), a simulated scan's clamping truth
(:class:`schemas.BladeClampingTruth`), transforms (JSON), path outputs.

Meshes are in mm in the blade's CAD frame {W}; a file in metres (or ×1000 off) is refused with
that said (:class:`libcal.blade.Mesh` checks). A path file holds, per waypoint, the contact point
and outward normal in {W} (mm), the strip axis, the feed (mm/s), the strip index and the side
(+1 suction, −1 pressure, 0 unknown). A blade scan is a NumPy ``.npz`` archive with the keys of
:data:`SCAN_KEYS` (:class:`BladeScanFile`); the path transformer archives its scans in it. Every
reader raises :class:`DocumentError` naming the file and the problem; writes are atomic.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from zipfile import BadZipFile

import numpy as np
from pydantic import TypeAdapter, ValidationError

from libcal.blade import GrindingPath, Mesh, contact_frames
from libcal.path import (
    CheckViews,
    JointPath,
    RobotProgram,
    krl_program,
    path_to_csv,
    path_to_dict,
    program_csv,
    rapid_program,
)
from schemas.blade import BladeRegistrationDocument, CheckViewRow, CheckViewsDocument
from schemas.geometry import Transform
from schemas.truth import BladeClampingTruth
from services.io._cloud_open3d import check_ply_counts
from services.io._documents import D, document_data
from services.io._errors import DocumentError, describe_validation_error
from services.io._files import format_json, read_json, write_text
from services.io.pointclouds import read_cloud

MESH_SUFFIXES = (".stl", ".ply", ".obj")
PATH_COLUMNS = ("x", "y", "z", "nx", "ny", "nz", "ax", "ay", "az", "feed", "strip", "side")
#: Bytes of a binary STL's header (80) and triangle count (4), and of one triangle record.
_STL_HEADER, _STL_TRIANGLE = 84, 50
#: The largest strip or side index of a path: what an ``int32`` (the robot controllers') holds.
MAX_PATH_INDEX = 2**31 - 1


def _mesh_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise DocumentError(
            path, f"unknown mesh format {path.suffix!r}; use one of {', '.join(MESH_SUFFIXES)}"
        )
    return suffix


def read_mesh(path: Path) -> Mesh:
    """Load a triangle mesh (mm, {W}); coincident vertices (STL stores them per face) are merged."""
    suffix = _mesh_suffix(path)
    if not path.is_file():
        raise DocumentError(path, "no such file")
    check_mesh_counts(path, suffix)
    import open3d as o3d  # half a second: loaded by the first mesh read, not by every importer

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


def check_mesh_counts(path: Path, suffix: str) -> None:
    """Refuse a mesh file whose header declares more vertices, faces or triangles than its data
    can hold (PLY elements, a binary STL's triangle count), before Open3D allocates them.

    An ASCII STL (``solid …``, not the size of a binary one) and OBJ declare no counts.
    """
    if suffix == ".ply":
        with path.open("rb") as f:
            check_ply_counts(path, f.read())
        return
    if suffix != ".stl":
        return
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(_STL_HEADER)
    if len(head) < _STL_HEADER:
        return  # shorter than a binary header: ASCII or nothing, which read_mesh refuses
    declared = int.from_bytes(head[80:84], "little")
    need = _STL_HEADER + declared * _STL_TRIANGLE
    if need == size or head.startswith(b"solid"):
        return
    if need > size:
        raise DocumentError(
            path,
            f"triangle count: the binary STL header declares {declared} triangles ({need} bytes); "
            f"the file holds {size}",
        )


def write_mesh(path: Path, mesh: Mesh) -> None:
    """Write ``mesh`` as STL, PLY or OBJ (by suffix), atomically."""
    suffix = _mesh_suffix(path)
    import open3d as o3d

    out = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices.copy()),
        o3d.utility.Vector3iVector(mesh.faces.astype(np.int32)),
    )
    if suffix != ".obj":  # STL carries face normals; OBJ cannot, and Open3D warns on stdout about them
        out.compute_triangle_normals()
    with _replacing(path, suffix) as tmp:
        if not o3d.io.write_triangle_mesh(tmp, out, write_ascii=False):
            raise DocumentError(path, "Open3D could not write the mesh")


@contextlib.contextmanager
def _replacing(path: Path, suffix: str) -> Iterator[Path]:
    """A temporary file beside ``path`` for the block to write; moved over ``path`` if it succeeds.

    The file gets the usual permissions (0666 minus the umask), not the temporary's 0600.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _path_from_table(path: Path, table: np.ndarray) -> GrindingPath:
    for k in (PATH_COLUMNS.index("strip"), PATH_COLUMNS.index("side")):
        column = table[:, k]
        bad = ~(np.isfinite(column) & (np.abs(column) <= MAX_PATH_INDEX) & (column == np.round(column)))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise DocumentError(
                path,
                f"waypoint {i}: {PATH_COLUMNS[k]} is {column[i]!r}; expected an integer within "
                f"±{MAX_PATH_INDEX}",
            )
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
        try:
            fields = reader.fieldnames or []
            missing = [c for c in PATH_COLUMNS[:-1] if c not in fields]
            if missing:
                raise DocumentError(path, f"missing columns {missing}; need {', '.join(PATH_COLUMNS)}")
            rows_csv = list(reader)
        except csv.Error as exc:  # e.g. a field longer than csv.field_size_limit()
            raise DocumentError(path, f"line {reader.line_num}: {exc}") from None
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


def write_joint_path(path: Path, grinding_path: GrindingPath, plan: JointPath) -> None:
    """Write the planned path as JSON or CSV (by suffix), atomically (robot programs:
    :func:`write_program`)."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        write_text(path, format_json(path_to_dict(grinding_path, plan)) + "\n")
    elif suffix == ".csv":
        write_text(path, path_to_csv(grinding_path, plan))
    else:
        raise DocumentError(path, f"unknown output format {path.suffix!r}; use .json or .csv")


#: Robot-program formats of :func:`write_program`: ABB RAPID, KUKA KRL, generic CSV.
PROGRAM_FORMATS: tuple[str, ...] = ("rapid", "krl", "csv")


def program_files(out_dir: Path, fmt: str, name: str = "GrindPath") -> list[Path]:
    """The files :func:`write_program` writes for ``fmt``: ``<name>.mod``; ``<name>.src`` and
    ``<name>.dat``; ``<name>.csv``."""
    suffixes = {"rapid": (".mod",), "krl": (".src", ".dat"), "csv": (".csv",)}
    if fmt not in suffixes:
        raise ValueError(f"program: unknown format {fmt!r}; use one of {', '.join(PROGRAM_FORMATS)}")
    return [out_dir / f"{name}{suffix}" for suffix in suffixes[fmt]]


def write_program(
    out_dir: Path, program: RobotProgram, fmt: str, *, name: str = "GrindPath", rapid_mode: str = "robtargets"
) -> list[Path]:
    """Write ``program`` in ``fmt`` (:data:`PROGRAM_FORMATS`) into ``out_dir``, each file atomically;
    the files written (:func:`program_files`). ``rapid_mode`` as in :func:`libcal.path.rapid_program`.

    Raises
    ------
    ValueError
        On an unknown format, a name that is not an identifier of the language or a bad mode.
    """
    files = program_files(out_dir, fmt, name)
    if fmt == "rapid":
        texts = [rapid_program(program, module_name=name, mode=rapid_mode)]
    elif fmt == "krl":
        texts = list(krl_program(program, name=name))
    else:
        texts = [program_csv(program)]
    for file, text in zip(files, texts, strict=True):
        write_text(file, text)
    return files


#: The arrays of a blade-scan archive (``.npz``).
SCAN_KEYS = ("points_S", "pose_index", "q")


@dataclass(frozen=True, eq=False)
class BladeScanFile:
    """A multi-pose scan of the blade the robot holds, as stored in a ``.npz`` archive.

    Attributes
    ----------
    points_S : (M, 3) float32 mm in {S}, the clouds of all poses concatenated in pose order.
    pose_index : (M,) int64 in [0, K), the pose each point was measured at.
    q : (K, n) float64, the joint readings reported at the poses, rad (these map the scan).
    """

    points_S: np.ndarray
    pose_index: np.ndarray
    q: np.ndarray


def write_blade_scan(path: Path, points_S: np.ndarray, pose_index: np.ndarray, q: np.ndarray) -> None:
    """Write a blade scan as ``.npz`` (:data:`SCAN_KEYS`: float32 mm {S}, int64, float64 rad), atomically."""
    if path.suffix.lower() != ".npz":
        raise DocumentError(path, f"a blade scan is a .npz archive, not {path.suffix or 'no suffix'!r}")
    with _replacing(path, ".npz") as tmp, tmp.open("wb") as fh:
        np.savez(
            fh,
            points_S=np.asarray(points_S, dtype=np.float32),
            pose_index=np.asarray(pose_index, dtype=np.int64),
            q=np.asarray(q, dtype=np.float64),
        )


def read_blade_scan(path: Path) -> BladeScanFile:
    """Load a blade scan written by :func:`write_blade_scan` (or archived by the path transformer).

    Checks the keys, shapes, dtypes and values: finite points and readings, pose indices within
    the readings' rows. Raises :class:`DocumentError` naming the file and the array.
    """
    if not path.is_file():
        raise DocumentError(path, "no such file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            missing = [k for k in SCAN_KEYS if k not in npz.files]
            if missing:
                raise DocumentError(
                    path, f"missing arrays {missing}; a blade scan holds {', '.join(SCAN_KEYS)}"
                )
            p, index, q = (np.asarray(npz[k]) for k in SCAN_KEYS)
    except (BadZipFile, OSError, ValueError, EOFError) as exc:
        raise DocumentError(path, f"not a NumPy .npz archive ({exc})") from exc
    floats = np.issubdtype(p.dtype, np.floating) and np.issubdtype(q.dtype, np.floating)
    checks = (
        (
            p.ndim == 2 and p.shape[1:] == (3,) and len(p) > 0,
            f"points_S: expected (M, 3), M ≥ 1, got {p.shape}",
        ),
        (
            q.ndim == 2 and len(q) > 0 and q.shape[1] > 0,
            f"q: expected joint readings (K, n) rad, K, n ≥ 1, got shape {q.shape}",
        ),
        (floats, f"points_S, q: expected floating-point arrays, got {p.dtype}, {q.dtype}"),
        (
            floats and np.isfinite(p).all() and np.isfinite(q).all(),
            "points_S, q: not all finite (NaN or inf)",
        ),
        (
            index.shape == p.shape[:1] and np.issubdtype(index.dtype, np.integer),
            f"pose_index: expected integers of shape ({len(p)},), got {index.dtype} {index.shape}",
        ),
    )
    for ok, problem in checks:
        if not ok:
            raise DocumentError(path, problem)
    if index.min() < 0 or index.max() >= len(q):
        raise DocumentError(
            path,
            f"pose_index: entries must lie in [0, {len(q) - 1}] (rows of q), got {index.min()}…{index.max()}",
        )
    return BladeScanFile(p.astype(np.float32), index.astype(np.int64), q.astype(np.float64))


_TRANSFORM: TypeAdapter[Any] = TypeAdapter(Transform)


def read_transform(path: Path, key: str) -> np.ndarray:
    """A rigid transform (4, 4) mm from a JSON file: a bare 4×4 list, or an object with it under ``key``."""
    doc = read_json(path)
    value = doc.get(key) if isinstance(doc, dict) else doc
    where = f"{key}: " if isinstance(doc, dict) else ""
    if value is None:
        raise DocumentError(path, f"{key}: missing; expected a 4×4 transform, bare or under {key!r}")
    try:
        return np.asarray(_TRANSFORM.validate_python(value), dtype=np.float64)
    except ValidationError as exc:
        raise DocumentError(path, where + describe_validation_error(exc)) from exc


def _blade_document(path: Path, cls: type[D], legacy_key: str) -> D:
    """Load ``path`` as a ``cls`` document; a file without ``schema_id`` that has ``legacy_key``
    (written before the schema had an id, with the same fields) is read as the current version."""
    data = read_json(path)
    expected = cls.schema_id_value()
    if not isinstance(data, dict):
        raise DocumentError(path, f"expected a JSON object (a {expected} document)")
    if "schema_id" not in data and legacy_key in data:
        data = {"schema_id": expected, **data}
    found = data.get("schema_id")
    if found != expected:
        what = "missing" if found is None else f"this is a {found!r} document"
        raise DocumentError(path, f"schema_id: {what}; expected {expected!r}")
    try:
        return cls.model_validate(data)
    except ValidationError as exc:
        raise DocumentError(path, describe_validation_error(exc)) from exc


def write_registration(path: Path, document: BladeRegistrationDocument) -> None:
    """Write a registration (:class:`schemas.blade.BladeRegistrationDocument`) as JSON, atomically."""
    write_text(path, format_json(document_data(document)) + "\n")


def read_registration(path: Path) -> BladeRegistrationDocument:
    """Load a registration file (``grindcell.blade-registration/1``, or the same fields without a
    ``schema_id`` as ``grindcell register`` wrote them before); :class:`DocumentError` naming the field."""
    return _blade_document(path, BladeRegistrationDocument, "registration")


def write_check_views(path: Path, document: CheckViewsDocument) -> None:
    """Write a check-views file (:class:`schemas.blade.CheckViewsDocument`) as JSON, atomically."""
    write_text(path, format_json(document_data(document)) + "\n")


def read_check_views(path: Path) -> CheckViewsDocument:
    """Load a check-views file (``grindcell.check-views/1``, or the same fields without a
    ``schema_id``); :class:`DocumentError` naming the field. Every view has as many joints as the
    first, the waypoints are in path order and within the path's ``waypoints``."""
    return _blade_document(path, CheckViewsDocument, "views")


def clamping_truth_path(scan: Path) -> Path:
    """Where a simulated scan's clamping truth is written: ``scan.npz`` → ``scan.clamping.json``."""
    return scan.with_name(f"{scan.stem}.clamping.json")


def write_clamping_truth(path: Path, document: BladeClampingTruth) -> None:
    """Write a simulated scan's clamping truth (:class:`schemas.BladeClampingTruth`) as JSON, atomically."""
    write_text(path, format_json(document_data(document)) + "\n")


def read_clamping_truth(path: Path) -> BladeClampingTruth:
    """Load a clamping-truth file (``grindcell.blade-clamping-truth/1``, or the same fields without a
    ``schema_id`` as ``grindcell scan-blade`` wrote them before); :class:`DocumentError` naming the field."""
    return _blade_document(path, BladeClampingTruth, "T_E_W_true")


def check_views_document(
    views: CheckViews,
    strip: np.ndarray,
    *,
    per_strip: int,
    path: str,
    waypoints: int,
    registration: str,
    calibration: str,
    calibration_sha256: str,
    T_E_W: np.ndarray,
    T_T_S: np.ndarray,
) -> CheckViewsDocument:
    """The document of check ``views`` (K views, ``strip`` (K,)) planned for the path, clamping
    ``T_E_W`` (4, 4) mm, calibration and belt ``T_T_S`` (4, 4) mm named."""
    return CheckViewsDocument(
        path=path,
        waypoints=waypoints,
        registration=registration,
        calibration=calibration,
        calibration_sha256=calibration_sha256,
        T_E_W=np.asarray(T_E_W).tolist(),
        T_T_S=np.asarray(T_T_S).tolist(),
        per_strip=per_strip,
        retract_mm=views.retract,
        views=[
            CheckViewRow(waypoint=int(i), strip=int(s), q_rad=q.tolist())
            for i, s, q in zip(views.waypoint, strip, views.q, strict=True)
        ],
    )


def check_views_of(document: CheckViewsDocument) -> CheckViews:
    """The check views of a check-views document: joint targets (K, n) rad, waypoints, retract mm."""
    return CheckViews(
        q=np.array([row.q_rad for row in document.views], dtype=np.float64),
        waypoint=np.array([row.waypoint for row in document.views], dtype=np.int64),
        retract=document.retract_mm,
    )


def read_view_joints(path: Path) -> np.ndarray:
    """The joint readings per view ``(K, n)`` rad of a sidecar file: JSON (``{"q_rad": [[…], …]}``
    or a bare list of rows) or CSV (one row per view, an optional header line of names).

    Raises :class:`DocumentError` naming the file, the row and the problem.
    """
    suffix = path.suffix.lower()
    if suffix == ".json":
        doc = read_json(path)
        rows = doc.get("q_rad") if isinstance(doc, dict) else doc
        if not isinstance(rows, list):
            raise DocumentError(path, 'q_rad: expected a list of joint rows (rad), bare or under "q_rad"')
    elif suffix == ".csv":
        if not path.is_file():
            raise DocumentError(path, "no such file")
        lines = [r for r in csv.reader(io.StringIO(path.read_text(encoding="utf-8"))) if r]
        if lines and not _numeric(lines[0][0]):
            lines = lines[1:]  # a header of joint names
        rows = lines
    else:
        raise DocumentError(path, f"unknown joint-readings format {path.suffix!r}; use .csv or .json")
    if not rows:
        raise DocumentError(path, "no joint readings (one row per view, rad)")
    try:
        q = np.array([[float(v) for v in row] for row in rows], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DocumentError(path, f"joint readings: not a table of numbers (rad): {exc}") from exc
    if q.ndim != 2 or not np.isfinite(q).all():
        raise DocumentError(path, "joint readings: rows of unequal length, or not all finite")
    if np.abs(q).max() > 4 * np.pi:
        raise DocumentError(
            path, f"joint readings: {np.abs(q).max():.4g} is beyond ±4π; the readings are rad, not degrees"
        )
    return q


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_blade_clouds(clouds: list[Path], joints: Path | None) -> BladeScanFile:
    """A blade scan from ordinary point-cloud files, one per view (:func:`services.io.read_cloud`:
    PLY, PCD, XYZ/CSV/TXT, E57; mm), with the joint readings of each view in the sidecar ``joints``
    (:func:`read_view_joints`, rows in the order of ``clouds``), or none (a flange-frame or fixture
    scan: ``q`` is then (K, 0)).

    Raises :class:`DocumentError` naming the file and the problem.
    """
    points = [read_cloud(path).astype(np.float32) for path in clouds]
    if joints is None:
        q = np.zeros((len(points), 0))
    else:
        q = read_view_joints(joints)
        if len(q) != len(points):
            raise DocumentError(joints, f"joint readings: {len(q)} rows for {len(points)} cloud files")
    index = np.concatenate([np.full(len(p), k, dtype=np.int64) for k, p in enumerate(points)])
    return BladeScanFile(np.concatenate(points), index, q)


def read_any_blade_scan(scans: list[Path], joints: Path | None) -> BladeScanFile:
    """A blade scan from a ``.npz`` archive (:func:`read_blade_scan`) or from cloud files
    (:func:`read_blade_clouds`)."""
    if len(scans) == 1 and scans[0].suffix.lower() == ".npz":
        if joints is not None:
            raise DocumentError(joints, "joint readings: a .npz scan carries its own (q); give none")
        return read_blade_scan(scans[0])
    npz = [s for s in scans if s.suffix.lower() == ".npz"]
    if npz:
        raise DocumentError(npz[0], "a .npz scan is a whole scan: give it alone, not with other files")
    return read_blade_clouds(scans, joints)
