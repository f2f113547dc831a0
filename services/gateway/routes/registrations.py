"""``/v1/blade-registrations``: request (202 + Location), get, list, robot targets as RAPID/CSV/JSON."""

from __future__ import annotations

from typing import Annotated, Any, cast

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse, Response
from sqlalchemy import select
from sqlalchemy.orm import Session

from services.gateway.api_models import BladeRegistration, BladeRegistrationCreate, BladeRegistrationPage
from services.gateway.auth import Principal, require
from services.gateway.db import Artifact, Registration
from services.gateway.deps import (
    API,
    BlobsDep,
    DbDep,
    RegistrationsDep,
    SettingsDep,
    StoreDep,
    calibration_ref,
    decode_cursor,
    encode_cursor,
    iso,
    iso_or_none,
    parse_calibration_id,
    read_by_id,
)
from services.gateway.idempotency import Created, body_digest, run_once
from services.gateway.problems import ProblemError, problem_responses
from services.gateway.registrations import OUTPUTS, new_registration_id
from services.logs import current_context
from services.store import CalibrationStore

router = APIRouter(prefix=f"{API}/blade-registrations", tags=["blade registrations"])


def registration_out(reg: Registration) -> dict[str, Any]:
    """The JSON representation of a registration."""
    href = f"{API}/blade-registrations/{reg.id}"
    targets = None
    if reg.outputs:
        targets = {fmt: f"{href}/targets?format={fmt}" for fmt in reg.outputs}
    stamps = {k: getattr(reg, k) for k in ("started_at", "finished_at")}
    return {
        "id": reg.id,
        "href": href,
        "cell_id": reg.cell_id,
        "status": reg.status,
        "job_order": reg.job_order,
        "equipment": reg.equipment,
        "blade_serial": reg.blade_serial,
        "request": reg.request,
        "calibration": calibration_ref(reg.calibration_cell, reg.calibration_version).model_dump(mode="json"),
        "attempts": reg.attempts,
        "message": reg.message,
        "outcome": reg.outcome,
        "targets": targets,
        "error": reg.error,
        "idempotency_key": reg.idempotency_key,
        "correlation_id": reg.correlation_id,
        "created_at": iso(reg.created_at),
        "updated_at": iso(reg.updated_at),
        **{k: iso_or_none(v) for k, v in stamps.items()},
    }


def calibration_of(store: CalibrationStore, cell: str, wanted: str | None) -> tuple[str, int]:
    """The (cell, version) a registration uses: the named calibration, or ``cell``'s active one."""
    if wanted is None:
        activation = store.active(cell)
        if activation is None:
            raise ProblemError(
                "no-active-calibration", 409, f"cell {cell!r} has no active calibration; name one"
            )
        return cell, activation.version
    named_cell, version = parse_calibration_id(wanted)
    try:
        store.load(named_cell, version)
    except ValueError as exc:
        raise ProblemError("not-found", 404, str(exc)) from None
    return named_cell, version


def _check_uploads(s: Session, body: BladeRegistrationCreate) -> None:
    uploads = (("blade-model", body.blade_model_id), ("path", body.path_id), ("blade-scan", body.scan_id))
    for kind, artifact_id in uploads:
        if (
            artifact_id is not None
            and s.scalar(select(Artifact.id).where(Artifact.kind == kind, Artifact.id == artifact_id)) is None
        ):
            raise ProblemError("not-found", 404, f"no {kind} {artifact_id!r}")


@router.post(
    "",
    operation_id="createBladeRegistration",
    status_code=202,
    response_model=BladeRegistration,
    summary="Request a blade registration and path transformation",
    responses={
        202: {
            "description": "Accepted: stored and queued; poll its Location.",
            "headers": {
                "Location": {"schema": {"type": "string"}, "description": "The registration resource."},
                "Retry-After": {"schema": {"type": "integer"}, "description": "Seconds until a useful poll."},
            },
        },
        **problem_responses(400, 401, 403, 404, 409, 422),
    },
)
def create_registration(
    body: BladeRegistrationCreate,
    request: Request,
    principal: Annotated[Principal, Depends(require("operate"))],
    settings: SettingsDep,
    store: StoreDep,
    db: DbDep,
    engine: RegistrationsDep,
) -> JSONResponse:
    """Queue the registration; the cell runs it when no calibration job holds the robot."""
    cell, version = calibration_of(store, settings.cell_id, body.calibration)

    def create(s: Session) -> Created:
        _check_uploads(s, body)
        reg = Registration(
            id=new_registration_id(),
            cell_id=settings.cell_id,
            status="queued",
            job_order=body.job_order,
            equipment=body.equipment,
            blade_serial=body.blade_serial,
            request=body.model_dump(mode="json"),
            calibration_cell=cell,
            calibration_version=version,
            message="queued",
            idempotency_key=request.headers.get("Idempotency-Key"),
            correlation_id=current_context().get("correlation_id"),
        )
        s.add(reg)
        s.flush()
        out = registration_out(reg)
        return Created(202, out, out["href"], {"Retry-After": str(settings.gateway_retry_after_s)})

    response = run_once(request, db, principal, body_digest(body.model_dump_json().encode()), create)
    engine.kick()
    return response


def _load(s: Session, reg_id: str) -> Registration:
    reg = s.scalar(select(Registration).where(Registration.id == reg_id))
    if reg is None:
        raise ProblemError("not-found", 404, f"blade registration {reg_id!r} does not exist")
    return reg


@router.get(
    "/{registration_id}",
    operation_id="getBladeRegistration",
    response_model=BladeRegistration,
    summary="Get a blade registration",
    responses=problem_responses(401, 403, 404),
)
async def get_registration(
    registration_id: str, db: DbDep, _: Annotated[Principal, Depends(require("read"))]
) -> JSONResponse:
    """Status, figures, links to the robot targets, error."""
    # Polled by the MES like a job: one Core read, no ORM (see read_by_id).
    row = await read_by_id(db, Registration.__table__, registration_id, "blade registration")
    return JSONResponse(registration_out(cast(Registration, row)))


@router.get(
    "",
    operation_id="listBladeRegistrations",
    response_model=BladeRegistrationPage,
    summary="List blade registrations",
    responses=problem_responses(400, 401, 403, 422),
)
def list_registrations(
    db: DbDep,
    _: Annotated[Principal, Depends(require("read"))],
    blade_serial: Annotated[str | None, Query(max_length=128)] = None,
    job_order: Annotated[str | None, Query(max_length=128)] = None,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
    cursor: Annotated[str | None, Query(max_length=200)] = None,
) -> dict[str, Any]:
    """Registrations newest first; follow ``next_cursor`` for older ones."""
    query = select(Registration).order_by(Registration.seq.desc()).limit(limit + 1)
    if blade_serial is not None:
        query = query.where(Registration.blade_serial == blade_serial)
    if job_order is not None:
        query = query.where(Registration.job_order == job_order)
    if cursor is not None:
        query = query.where(Registration.seq < decode_cursor(cursor))
    with db.session() as s:
        rows = list(s.scalars(query))
    page = rows[:limit]
    return {
        "items": [registration_out(r) for r in page],
        "next_cursor": encode_cursor(page[-1].seq) if len(rows) > limit else None,
    }


@router.get(
    "/{registration_id}/targets",
    operation_id="getBladeRegistrationTargets",
    summary="Download the robot targets (RAPID module, KRL program and data, CSV or JSON)",
    responses={
        200: {"content": {media: {} for media, _ in OUTPUTS.values()}},
        **problem_responses(401, 403, 404, 409, 422),
    },
)
def targets(
    registration_id: str,
    db: DbDep,
    blobs: BlobsDep,
    _: Annotated[Principal, Depends(require("read"))],
    format: Annotated[
        str,
        Query(
            pattern=f"^({'|'.join(OUTPUTS)})$",
            description="rapid (ABB module), krl-src / krl-dat (KUKA program and its data), csv or json.",
        ),
    ] = "rapid",
) -> Response:
    """The targets of a transformed registration (409 while it has none)."""
    with db.session() as s:
        reg = _load(s, registration_id)
        if not reg.outputs:
            raise ProblemError(
                "no-targets", 409, f"registration {registration_id} has no targets ({reg.status})"
            )
        if format not in reg.outputs:  # no robot program for a path that is not feasible
            raise ProblemError(
                "no-targets",
                409,
                f"registration {registration_id} has no {format} targets: the path is not feasible",
            )
        sha = reg.outputs[format]
    media_type, suffix = OUTPUTS[format]
    return Response(
        blobs.get(sha),
        media_type=media_type,
        headers={"Content-Disposition": f'attachment; filename="{registration_id}.{suffix}"'},
    )
