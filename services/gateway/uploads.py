"""Validation of uploads before anything is stored: size, media type, content.

A blade model is a triangle mesh of the blade in its CAD frame {W} (STL, PLY or OBJ, mm); a
grinding path is the path file of ``services.io.blade_files`` (CSV with the header
``x,y,z,nx,ny,nz,ax,ay,az,feed,strip,side`` or JSON ``{"waypoints": [...]}``); a blade scan is
the ``.npz`` archive of ``services.io.blade_files.write_blade_scan`` (``points_S`` (M, 3) mm in
{S}, ``pose_index`` (M,), ``q`` (K, n) rad); a calibration dataset is the measurement CSV/TSV of
``grindcell dataset import`` (``services.io.read_measurements``), converted to the same dataset
document and checked the same way (:func:`services.io.check_measurements`). All are read with the
same readers the command line uses, from a temporary file; an archive is first checked not to
expand past its limit.
"""

from __future__ import annotations

import io
import math
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from fastapi import Request

from libcal.blade import GrindingPath, Mesh
from libcal.robots import available_robots
from schemas.calibration import CalibrationDataset
from services.gateway.problems import ProblemError
from services.io import (
    AngleUnit,
    DocumentError,
    LengthUnit,
    check_measurements,
    data_to_dataset,
    read_measurements,
    resolve_robot,
)

if TYPE_CHECKING:
    from services.io.blade_files import BladeScanFile

# services.io.blade_files (libcal.path, scipy; Open3D for meshes) is imported by the readers below
# when an upload arrives, not with the gateway: it would add a second to the gateway's start-up.

#: Media type → file suffix of the blade-model reader.
MESH_MEDIA_TYPES = {"model/stl": ".stl", "model/obj": ".obj", "application/vnd.grindcell.ply": ".ply"}
#: Media type → file suffix of the path reader.
PATH_MEDIA_TYPES = {"text/csv": ".csv", "application/json": ".json"}
#: Media type → file suffix of the blade-scan reader.
SCAN_MEDIA_TYPES = {"application/vnd.grindcell.blade-scan+npz": ".npz"}
#: A blade scan uploaded as cloud files with a joints sidecar (:mod:`services.gateway.scan_files`),
#: stored as the ``.npz`` of :data:`SCAN_MEDIA_TYPES`.
SCAN_FORM_MEDIA = "multipart/form-data"
#: Media type → file suffix of the measurement-CSV reader.
DATASET_MEDIA_TYPES = {"text/csv": ".csv", "text/tab-separated-values": ".tsv"}
#: How far an uploaded archive may expand: its arrays' bytes over the upload limit.
NPZ_EXPANSION = 4

T = TypeVar("T")


def media_type(request: Request) -> str:
    """The request's media type without parameters, lower case."""
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


def require_media(request: Request, allowed: dict[str, str]) -> str:
    """The request's media type, or the 415 problem naming the allowed ones."""
    media = media_type(request)
    if media not in allowed:
        raise ProblemError(
            "unsupported-media-type",
            415,
            f"Content-Type {media or '(none)'}: expected one of {sorted(allowed)}",
        )
    return media


async def read_limited(request: Request, limit: int) -> bytes:
    """The request body, refused with 413 past ``limit`` bytes (declared or streamed)."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise ProblemError(
            "too-large", 413, f"the upload is {declared} bytes; the limit is {limit}", limit=limit
        )
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise ProblemError(
                "too-large", 413, f"the upload exceeds the limit of {limit} bytes", limit=limit
            )
        chunks.append(chunk)
    if size == 0:
        raise ProblemError("empty-upload", 422, "the upload is empty")
    return b"".join(chunks)


def parse_upload(data: bytes, suffix: str, reader: Callable[[Path], T], kind: str) -> T:
    """``reader`` applied to ``data`` saved with ``suffix``; the 422 problem if it does not read."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"upload{suffix}"
        path.write_bytes(data)
        try:
            return reader(path)
        except DocumentError as exc:
            raise ProblemError(
                f"invalid-{kind}", 422, f"not a valid {suffix[1:]} {kind}: {exc.problem}"
            ) from None
        except (ValueError, RuntimeError) as exc:
            raise ProblemError(f"invalid-{kind}", 422, f"not a valid {suffix[1:]} {kind}: {exc}") from None
        except MemoryError:
            raise ProblemError(
                f"invalid-{kind}",
                413,
                f"not a readable {suffix[1:]} {kind}: it needs more memory than there is",
            ) from None


def mesh_summary(mesh: Mesh) -> dict[str, Any]:
    """Vertex and face counts and the extent (mm) of a blade model."""
    v = mesh.vertices
    return {
        "vertices": len(v),
        "faces": len(mesh.faces),
        "min_mm": v.min(axis=0).tolist(),
        "max_mm": v.max(axis=0).tolist(),
    }


def path_summary(path: GrindingPath) -> dict[str, Any]:
    """Waypoint and strip counts and the extent of the contact points (mm) of a path."""
    p = path.T_W_P[:, :3, 3]
    return {
        "waypoints": len(p),
        "strips": len(set(path.strip.tolist())),
        "min_mm": p.min(axis=0).tolist(),
        "max_mm": p.max(axis=0).tolist(),
    }


def check_npz(data: bytes, limit: int) -> None:
    """Refuse (422) an ``.npz`` whose members expand past ``limit`` bytes in all, or whose array
    headers claim more data than their member holds — before NumPy allocates anything."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = archive.infolist()
            total = sum(m.file_size for m in members)
            if total > limit:
                raise ProblemError(
                    "invalid-blade-scan",
                    422,
                    f"not a valid npz blade-scan: its arrays expand to {total} bytes; the limit is {limit}",
                )
            for member in members:
                if member.filename.endswith(".npy"):
                    with archive.open(member) as f:
                        fmt = np.lib.format
                        v1 = fmt.read_magic(f) == (1, 0)
                        header = fmt.read_array_header_1_0 if v1 else fmt.read_array_header_2_0
                        shape, _, dtype = header(f)
                    claimed = math.prod(shape) * dtype.itemsize
                    if claimed > member.file_size:
                        raise ProblemError(
                            "invalid-blade-scan",
                            422,
                            f"not a valid npz blade-scan: {member.filename} claims {claimed} bytes of "
                            f"data in a {member.file_size}-byte member",
                        )
    except (zipfile.BadZipFile, ValueError, EOFError, OSError, NotImplementedError) as exc:
        raise ProblemError("invalid-blade-scan", 422, f"not a valid npz blade-scan: {exc}") from None


def scan_summary(scan: BladeScanFile) -> dict[str, Any]:
    """Point, pose and joint counts and the extent (mm, {S}) of a blade scan."""
    p = scan.points_S
    return {
        "points": len(p),
        "poses": len(scan.q),
        "joints": scan.q.shape[1],
        "min_mm": p.min(axis=0).tolist(),
        "max_mm": p.max(axis=0).tolist(),
    }


def load_scan(data: bytes, media: str, limit: int | None = None) -> BladeScanFile:
    """A blade scan's arrays; ``limit``: the most bytes they may expand to (None: a stored scan,
    checked when it was uploaded)."""
    if limit is not None:
        check_npz(data, limit)
    from services.io.blade_files import read_blade_scan

    return parse_upload(data, SCAN_MEDIA_TYPES[media], read_blade_scan, "blade-scan")


def load_mesh(data: bytes, media: str) -> Mesh:
    """A stored blade model's mesh."""
    from services.io.blade_files import read_mesh

    return parse_upload(data, MESH_MEDIA_TYPES[media], read_mesh, "blade-model")


def load_path(data: bytes, media: str) -> GrindingPath:
    """A stored path's waypoints."""
    from services.io.blade_files import read_path

    return parse_upload(data, PATH_MEDIA_TYPES[media], read_path, "path")


#: What :func:`summarize_upload` returns: ``("ok", (content, summary))`` or ``("refused",
#: (kind, status, detail, extra))`` of the :class:`ProblemError` (which does not pickle).
Summarized = tuple[str, tuple[Any, ...]]


def summarize_upload(kind: str, data: bytes, media: str, limit: int, options: dict[str, Any]) -> Summarized:
    """Read an upload of ``kind`` and summarise it, in a worker process (module level: pickled by
    name): the bytes to store (the upload, a dataset's document, or the ``.npz`` of a scan's cloud
    files) and the summary, or why it is refused. ``options`` are a dataset's robot, units and
    sphere diameter, or a multipart scan's ``content_type`` (with its boundary)."""
    try:
        if kind == "blade-model":
            return "ok", (data, mesh_summary(load_mesh(data, media)))
        if kind == "path":
            return "ok", (data, path_summary(load_path(data, media)))
        if kind == "blade-scan" and media == SCAN_FORM_MEDIA:
            from services.gateway.scan_files import scan_upload

            return "ok", scan_upload(data, options["content_type"])
        if kind == "blade-scan":
            return "ok", (data, scan_summary(load_scan(data, media, NPZ_EXPANSION * limit)))
        from services.io import document_data, format_json

        doc, summary = load_measurements(data, media, **options)
        return "ok", ((format_json(document_data(doc)) + "\n").encode(), summary)
    except ProblemError as exc:
        return "refused", (exc.kind, exc.status, exc.detail, exc.extra)
    except MemoryError:
        return "refused", (f"invalid-{kind}", 413, f"the {kind} needs more memory to read than there is", {})


def prepare_readers() -> None:
    """Import the readers :func:`summarize_upload` uses (in a worker process, ahead of uploads)."""
    import services.io.blade_files  # noqa: F401


def accepted(outcome: Summarized) -> tuple[bytes, dict[str, Any]]:
    """The content and summary of :func:`summarize_upload`'s outcome, or its refusal raised."""
    status, value = outcome
    if status != "ok":
        kind, code, detail, extra = value
        raise ProblemError(kind, code, detail, **extra)
    content, summary = value
    return content, summary


def load_measurements(
    data: bytes,
    media: str,
    robot: str,
    *,
    angle_unit: AngleUnit | None,
    length_unit: LengthUnit | None,
    sphere_diameter: float,
) -> tuple[CalibrationDataset, dict[str, Any]]:
    """The dataset document of an uploaded measurement CSV/TSV and what was understood of it.

    ``robot`` must be a built-in model name: the gateway reads no robot file named in a request
    (that would open the server's files to its clients). Refused with 422 naming the line and
    column, or the observation and joint of an implausible reading.
    """
    if robot not in available_robots():
        raise ProblemError(
            "unknown-robot",
            422,
            f"robot: {robot!r} is not a built-in model ({', '.join(available_robots())}); the gateway "
            "reads no robot files: import with grindcell dataset import --robot FILE instead",
        )
    model = resolve_robot(robot)

    def read(path: Path) -> tuple[CalibrationDataset, dict[str, Any]]:
        imported = read_measurements(
            path, model, angle_unit=angle_unit, length_unit=length_unit, sphere_diameter=sphere_diameter
        )
        check_measurements(path, imported)
        return data_to_dataset(imported.data), imported.summary()

    return parse_upload(data, DATASET_MEDIA_TYPES[media], read, "calibration-dataset")
