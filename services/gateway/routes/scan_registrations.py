"""``/v1/blade-scan-registrations``: a blade scan uploaded as ordinary files (PLY, PCD, XYZ, E57 or
``.npz``, with a joints sidecar) registered to an uploaded blade model — the registration document
``grindcell register`` writes, computed off the event loop, nothing stored."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse
from sqlalchemy import select

from schemas.blade import ScanFrame
from services.gateway.auth import Principal, require
from services.gateway.db import Artifact
from services.gateway.deps import API, BlobsDep, DbDep, OffloadDep, SettingsDep, StoreDep
from services.gateway.problems import ProblemError, problem_responses
from services.gateway.routes.registrations import calibration_of
from services.gateway.scan_files import (
    CLOUD_PART,
    ScanFileOptions,
    StoredInputs,
    form_schema,
    register_scan_files,
)
from services.gateway.uploads import accepted, read_limited, require_media

PATH = "/blade-scan-registrations"
router = APIRouter(prefix=API, tags=["blade registrations"])

_FORM = {"multipart/form-data": ""}
_CLOUDS = (
    "One point-cloud file per view, mm (PLY, PCD, XYZ/CSV/TXT; E57 in metres), the format by the file "
    "name's suffix; or one .npz blade scan (points_S, pose_index, q)."
)
_JOINTS = (
    "frame scanner-robot with cloud files: the joint readings per view, rad, in the order of the "
    'cloud parts (.csv: one row per view, an optional header; .json: {"q_rad": [[…], …]} or a bare '
    "list of rows)."
)
_ANSWER = (
    "The registration document (grindcell.blade-registration/1) grindcell register writes: "
    "registration.accepted is the verdict, registration.message why."
)
_FORM_DOC: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {"multipart/form-data": {"schema": form_schema(_CLOUDS, _JOINTS, (CLOUD_PART,))}},
    }
}


@router.post(
    PATH,
    operation_id="registerBladeScanFiles",
    summary="Register a blade scan of point-cloud files (PLY, PCD, XYZ, E57) to an uploaded blade model",
    responses={
        200: {"description": _ANSWER},
        **problem_responses(401, 403, 404, 409, 413, 415, 422),
    },
    openapi_extra=_FORM_DOC,
)
async def register_blade_scan_files(
    request: Request,
    _: Annotated[Principal, Depends(require("operate"))],
    settings: SettingsDep,
    store: StoreDep,
    db: DbDep,
    blobs: BlobsDep,
    offload: OffloadDep,
    blade_model_id: Annotated[
        str, Query(min_length=1, max_length=64, description="An uploaded blade model.")
    ],
    frame: Annotated[
        ScanFrame,
        Query(
            description="scanner-robot: clouds in {S} at the robot's readings (joints part, calibration); "
            "flange: clouds already in {E}; fixture: a part on a fixture, clouds in {S}, no robot "
            "(T_E_W is then {W} in {S})."
        ),
    ] = "scanner-robot",
    calibration: Annotated[
        str | None,
        Query(
            max_length=100,
            description="A calibration id (e.g. cell1:v3): frame scanner-robot maps the clouds with it "
            "(default the active one); flange records it (grindcell path needs it), as --calibration does.",
        ),
    ] = None,
    prior_standoff: Annotated[
        float | None,
        Query(
            gt=0.0,
            le=2000.0,
            description="A nominal prior: the root's bottom face this far out along z_E, mm; none: searched.",
        ),
    ] = None,
    prior_rotvec_deg: Annotated[
        str | None,
        Query(
            max_length=100,
            description="With prior_standoff: {W} turned in {E} by this rotation vector rx,ry,rz, degrees "
            "(default aligned).",
        ),
    ] = None,
    inlier_distance: Annotated[
        float | None,
        Query(gt=0.0, le=50.0, description="Inlier band around the CAD, mm; default grindcell register's."),
    ] = None,
    model_spacing: Annotated[
        float | None,
        Query(ge=0.05, le=50.0, description="CAD surface sampling, mm; default grindcell register's."),
    ] = None,
) -> JSONResponse:
    """The body is ``multipart/form-data``: one ``cloud`` file part per view and the ``joints``
    sidecar, read by the readers of ``grindcell register`` in a worker process and registered by
    the same workflow (same verdict and figures for the same files and calibration). Answers the
    registration document, accepted or refused by the registration. Unusable input — an unknown
    format, a sidecar missing or of another number of views, readings in degrees, a header
    declaring more points than the file holds — is refused (422) naming the part's file or the
    field; nothing is stored either way."""
    require_media(request, _FORM)
    if prior_rotvec_deg is not None and prior_standoff is None:
        raise ProblemError(
            "invalid-blade-scan", 422, "prior_rotvec_deg: turns the nominal prior; give prior_standoff too"
        )
    data = await read_limited(request, settings.gateway_max_upload_bytes)

    def inputs() -> StoredInputs:
        with db.session() as s:
            row = s.scalar(
                select(Artifact).where(Artifact.kind == "blade-model", Artifact.id == blade_model_id)
            )
            if row is None:
                raise ProblemError("not-found", 404, f"no blade-model {blade_model_id!r}")
            sha, media = row.sha256, row.media_type
        cal = None  # a scan no robot mapped records a calibration only where one is named
        if frame == "scanner-robot" or calibration is not None:
            cell, version = calibration_of(store, settings.cell_id, calibration)
            cal = store.load(cell, version).document, f"{cell}:v{version}"
        return StoredInputs(blade_model_id, blobs.get(sha), media, cal)

    stored = await offload.run(inputs)
    options = ScanFileOptions(frame, prior_standoff, prior_rotvec_deg, inlier_distance, model_spacing)
    content_type = request.headers.get("content-type", "")
    document, _accepted = accepted(
        await offload.run_process(register_scan_files, data, content_type, stored, options)
    )
    return JSONResponse(document)
