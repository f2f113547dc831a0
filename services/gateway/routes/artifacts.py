"""``/v1/blade-models``, ``/v1/paths``, ``/v1/blade-scans`` and ``/v1/calibration-datasets``:
validated uploads stored content-addressed; list, get, download."""

from __future__ import annotations

import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse, Response
from sqlalchemy import select
from sqlalchemy.orm import Session

from services.gateway.api_models import Artifact, ArtifactList
from services.gateway.auth import Principal, require
from services.gateway.blobs import BlobStore
from services.gateway.db import Artifact as ArtifactRow
from services.gateway.db import Database
from services.gateway.deps import API, BlobsDep, DbDep, OffloadDep, SettingsDep, iso
from services.gateway.idempotency import Created, body_digest, run_once
from services.gateway.problems import ProblemError, problem_responses
from services.gateway.scan_files import CLOUD_PART, JOINTS_PART, form_schema
from services.gateway.uploads import (
    DATASET_MEDIA_TYPES,
    MESH_MEDIA_TYPES,
    PATH_MEDIA_TYPES,
    SCAN_FORM_MEDIA,
    SCAN_MEDIA_TYPES,
    accepted,
    read_limited,
    require_media,
    summarize_upload,
)
from services.io import AngleUnit, LengthUnit

router = APIRouter(prefix=API, tags=["blade models and paths"])

NameQuery = Annotated[
    str,
    Query(
        min_length=1, max_length=128, pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$", description="Unique per kind."
    ),
]
_COLLECTION = {
    "blade-model": "blade-models",
    "path": "paths",
    "blade-scan": "blade-scans",
    "dataset": "calibration-datasets",
}
#: The first letter of an upload's id, by kind.
_ID_PREFIX = {"blade-model": "b", "path": "p", "blade-scan": "s", "dataset": "d"}


def artifact_out(row: ArtifactRow) -> dict[str, Any]:
    """The JSON representation of an upload."""
    return {
        "id": row.id,
        "kind": row.kind,
        "name": row.name,
        "sha256": row.sha256,
        "size_bytes": row.size_bytes,
        "media_type": row.media_type,
        "summary": row.summary,
        "created_at": iso(row.created_at),
        "href": f"{API}/{_COLLECTION[row.kind]}/{row.id}",
    }


@dataclass(frozen=True)
class _Uploads:
    """What storing an upload needs: the request (its Idempotency-Key), the database, the files."""

    request: Request
    db: Database
    blobs: BlobStore
    principal: Principal


def _uploads(
    request: Request,
    db: DbDep,
    blobs: BlobsDep,
    principal: Annotated[Principal, Depends(require("operate"))],
) -> _Uploads:
    return _Uploads(request, db, blobs, principal)


UploadsDep = Annotated[_Uploads, Depends(_uploads)]


async def _upload(
    to: _Uploads,
    settings: SettingsDep,
    offload: OffloadDep,
    kind: str,
    name: str,
    media_types: dict[str, str],
    **options: Any,
) -> JSONResponse:
    """Check an upload's type (415) and size (413), read it, then read and summarise its content
    in a worker process (:func:`~services.gateway.uploads.summarize_upload`: what it cannot read
    is refused, 422) and store it in a worker thread, off the event loop; nothing is stored when
    refused. ``options``: a dataset's robot, units and sphere diameter."""
    media = require_media(to.request, media_types)
    limit = settings.gateway_max_upload_bytes
    data = await read_limited(to.request, limit)
    content, summary = accepted(
        await offload.run_process(summarize_upload, kind, data, media, limit, options)
    )
    stored_media = "application/json" if kind == "dataset" else media
    if media == SCAN_FORM_MEDIA:  # cloud files and a sidecar, stored as the .npz scan
        stored_media = next(iter(SCAN_MEDIA_TYPES))
    return await offload.run(lambda: _store(to, kind, name, content, stored_media, summary))


def _store(
    to: _Uploads, kind: str, name: str, data: bytes, media: str, summary: dict[str, Any]
) -> JSONResponse:
    """Record a validated upload (its bytes first, then the row); same name + same bytes is a no-op."""

    def create(s: Session) -> Created:
        existing = s.scalar(select(ArtifactRow).where(ArtifactRow.kind == kind, ArtifactRow.name == name))
        sha = body_digest(data)
        if existing is not None:
            if existing.sha256 != sha:
                raise ProblemError("name-taken", 409, f"a {kind} named {name!r} exists with other content")
            return Created(200, artifact_out(existing), artifact_out(existing)["href"])
        to.blobs.put(data)
        row = ArtifactRow(
            id=f"{_ID_PREFIX[kind]}-{uuid.uuid4().hex[:16]}",
            kind=kind,
            name=name,
            sha256=sha,
            size_bytes=len(data),
            media_type=media,
            summary=summary,
        )
        s.add(row)
        s.flush()
        out = artifact_out(row)
        return Created(201, out, out["href"])

    digest = body_digest(f"{kind}\n{name}\n{media}\n".encode() + data)
    return run_once(to.request, to.db, to.principal, digest, create)


_UPLOAD_RESPONSES = {
    201: {"model": Artifact, "description": "Stored."},
    200: {"model": Artifact, "description": "The same name and content was stored already."},
    **problem_responses(401, 403, 409, 413, 415, 422),
}


def _upload_doc(media_types: dict[str, str]) -> dict[str, Any]:
    content = {m: {"schema": {"type": "string", "format": "binary"}} for m in media_types}
    return {"requestBody": {"required": True, "content": content}}


@router.post(
    "/blade-models",
    operation_id="uploadBladeModel",
    status_code=201,
    summary="Upload a blade model (a triangle mesh in {W}, mm: STL, PLY or OBJ)",
    responses=_UPLOAD_RESPONSES,
    openapi_extra=_upload_doc(MESH_MEDIA_TYPES),
)
async def upload_blade_model(
    to: UploadsDep, name: NameQuery, settings: SettingsDep, offload: OffloadDep
) -> JSONResponse:
    """The body is the file; its Content-Type names the format. Oversized (413), wrong type (415)
    or unreadable (422) uploads are refused and nothing is stored."""
    return await _upload(to, settings, offload, "blade-model", name, MESH_MEDIA_TYPES)


@router.post(
    "/paths",
    operation_id="uploadPath",
    status_code=201,
    summary="Upload a grinding path (CSV or JSON waypoints in {W}, mm)",
    responses=_UPLOAD_RESPONSES,
    openapi_extra=_upload_doc(PATH_MEDIA_TYPES),
)
async def upload_path(
    to: UploadsDep, name: NameQuery, settings: SettingsDep, offload: OffloadDep
) -> JSONResponse:
    """Waypoints (contact point, outward normal, strip axis, feed mm/s, strip, side), each a proper
    contact frame; refused like a blade model otherwise."""
    return await _upload(to, settings, offload, "path", name, PATH_MEDIA_TYPES)


_SCAN_DOC = _upload_doc(SCAN_MEDIA_TYPES)
_SCAN_DOC["requestBody"]["content"][SCAN_FORM_MEDIA] = {
    "schema": form_schema(
        "One point-cloud file per view in {S}, mm (PLY, PCD, XYZ/CSV/TXT; E57 in metres), the format "
        "by the file name's suffix.",
        "The joint readings per view, rad, in the order of the cloud parts (.csv or .json).",
        (CLOUD_PART, JOINTS_PART),
    )
}


@router.post(
    "/blade-scans",
    operation_id="uploadBladeScan",
    status_code=201,
    summary="Upload a blade scan (.npz: points_S (M, 3) mm in {S}, pose_index (M,), q (K, n) rad; clouds)",
    responses=_UPLOAD_RESPONSES,
    openapi_extra=_SCAN_DOC,
)
async def upload_blade_scan(
    to: UploadsDep, name: NameQuery, settings: SettingsDep, offload: OffloadDep
) -> JSONResponse:
    """A scan of the clamped blade taken elsewhere (``grindcell scan-blade`` writes one): the clouds
    of all poses in the scanner frame, the pose of each point and the joint readings at each pose.
    A registration with ``scan_source: upload`` registers it instead of scanning. Checked like the
    other uploads (finite values, pose indices within the readings, arrays no larger than
    4 × the upload limit unpacked). Or ``multipart/form-data``: one ``cloud`` file part per view
    in {S} and the ``joints`` sidecar, read as ``grindcell register`` reads them and stored as
    the ``.npz`` (a 422 names the part's file; clouds in {E} or of a part on a fixture are
    registered by ``POST /v1/blade-scan-registrations``)."""
    media_types = {**SCAN_MEDIA_TYPES, SCAN_FORM_MEDIA: ""}
    options = {"content_type": to.request.headers.get("content-type", "")}
    return await _upload(to, settings, offload, "blade-scan", name, media_types, **options)


@router.post(
    "/calibration-datasets",
    operation_id="uploadCalibrationDataset",
    status_code=201,
    summary="Upload measurements (CSV/TSV of joint readings and sphere centres) as a calibration dataset",
    responses=_UPLOAD_RESPONSES,
    openapi_extra=_upload_doc(DATASET_MEDIA_TYPES),
)
async def upload_calibration_dataset(
    to: UploadsDep,
    name: NameQuery,
    settings: SettingsDep,
    offload: OffloadDep,
    robot: Annotated[
        str, Query(min_length=1, max_length=64, description="A built-in robot model name (no files).")
    ],
    angle_unit: Annotated[
        AngleUnit | None, Query(description="Unit of the joint readings; default a header suffix, else rad.")
    ] = None,
    length_unit: Annotated[
        LengthUnit | None, Query(description="Unit of the lengths; default a header suffix, else mm.")
    ] = None,
    diameter: Annotated[float, Query(gt=0.0, le=1000.0, description="Sphere diameter, mm.")] = 60.0,
) -> JSONResponse:
    """The body is the CSV of ``grindcell dataset import`` (same columns, units and checks); what
    is stored, and downloaded from ``…/content``, is the ``grindcell.calibration-dataset/1``
    document that command writes. A line or column that cannot be read, readings outside the
    joint limits, degrees given as radians or metres given as mm are refused (422, naming the
    line, column or observation and the fix); nothing is stored then."""
    units = {"angle_unit": angle_unit, "length_unit": length_unit, "sphere_diameter": diameter}
    return await _upload(to, settings, offload, "dataset", name, DATASET_MEDIA_TYPES, robot=robot, **units)


def _lister(kind: str) -> Callable[..., dict[str, Any]]:
    def list_artifacts(db: DbDep, _: Annotated[Principal, Depends(require("read"))]) -> dict[str, Any]:
        with db.session() as s:
            rows = s.scalars(
                select(ArtifactRow).where(ArtifactRow.kind == kind).order_by(ArtifactRow.seq.desc())
            )
            return {"items": [artifact_out(r) for r in rows]}

    list_artifacts.__doc__ = f"Every uploaded {kind}, newest first."
    return list_artifacts


def _load(db: Database, kind: str, artifact_id: str) -> dict[str, Any]:
    with db.session() as s:
        row = s.scalar(select(ArtifactRow).where(ArtifactRow.kind == kind, ArtifactRow.id == artifact_id))
        if row is None:
            raise ProblemError("not-found", 404, f"no {kind} {artifact_id!r}")
        return artifact_out(row)


def _getter(kind: str) -> Callable[..., dict[str, Any]]:
    def get_artifact(
        artifact_id: str, db: DbDep, _: Annotated[Principal, Depends(require("read"))]
    ) -> dict[str, Any]:
        return _load(db, kind, artifact_id)

    get_artifact.__doc__ = f"One uploaded {kind}."
    return get_artifact


def _downloader(kind: str) -> Callable[..., Response]:
    def download_artifact(
        artifact_id: str, db: DbDep, blobs: BlobsDep, _: Annotated[Principal, Depends(require("read"))]
    ) -> Response:
        out = _load(db, kind, artifact_id)
        return Response(blobs.get(out["sha256"]), media_type=out["media_type"])

    download_artifact.__doc__ = f"The bytes of an uploaded {kind}, as uploaded."
    return download_artifact


for _kind, _op in (
    ("blade-model", "BladeModel"),
    ("path", "Path"),
    ("blade-scan", "BladeScan"),
    ("dataset", "CalibrationDataset"),
):
    _base = f"/{_COLLECTION[_kind]}"
    router.add_api_route(
        _base,
        _lister(_kind),
        methods=["GET"],
        operation_id=f"list{_op}s",
        response_model=ArtifactList,
        summary=f"List {_kind}s",
        responses=problem_responses(401, 403),
    )
    router.add_api_route(
        f"{_base}/{{artifact_id}}",
        _getter(_kind),
        methods=["GET"],
        operation_id=f"get{_op}",
        response_model=Artifact,
        summary=f"Get a {_kind}",
        responses=problem_responses(401, 403, 404),
    )
    router.add_api_route(
        f"{_base}/{{artifact_id}}/content",
        _downloader(_kind),
        methods=["GET"],
        operation_id=f"download{_op}",
        summary=f"Download a {_kind}",
        responses={200: {"content": {"application/octet-stream": {}}}, **problem_responses(401, 403, 404)},
    )
