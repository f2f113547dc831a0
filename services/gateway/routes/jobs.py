"""``/v1/calibration-jobs``: submit (202 + Location + Retry-After), get, list, observations, cancel."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, cast

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from schemas.jobs import StartCalibration
from services.gateway.api_models import (
    CalibrationJob,
    CalibrationJobCreate,
    CalibrationJobPage,
    ObservationList,
)
from services.gateway.auth import Principal, require
from services.gateway.db import CalibrationJob as JobRow
from services.gateway.db import Observation
from services.gateway.db.models import FINAL_STATUSES, JobStatus
from services.gateway.deps import (
    API,
    DbDep,
    EngineDep,
    JobColumns,
    SettingsDep,
    WriterDep,
    decode_cursor,
    encode_cursor,
    job_out,
    read_by_id,
)
from services.gateway.idempotency import Created, body_digest, run_once, run_once_queued
from services.gateway.jobs import new_job_id
from services.gateway.problems import ProblemError, problem_responses
from services.logs import current_context

router = APIRouter(prefix=f"{API}/calibration-jobs", tags=["calibration jobs"])


def _load(s: Session, job_id: str) -> JobRow:
    job = s.scalar(select(JobRow).where(JobRow.id == job_id))
    if job is None:
        raise ProblemError("not-found", 404, f"calibration job {job_id!r} does not exist")
    return job


@router.post(
    "",
    operation_id="createCalibrationJob",
    status_code=202,
    response_model=CalibrationJob,
    summary="Submit a calibration job",
    responses={
        202: {
            "description": "Accepted: the job is stored and queued; poll its Location.",
            "headers": {
                "Location": {"schema": {"type": "string"}, "description": "The job resource."},
                "Retry-After": {"schema": {"type": "integer"}, "description": "Seconds until a useful poll."},
            },
        },
        **problem_responses(400, 401, 403, 422),
    },
)
async def create_job(
    body: CalibrationJobCreate,
    request: Request,
    principal: Annotated[Principal, Depends(require("operate"))],
    settings: SettingsDep,
    db: DbDep,
    writer: WriterDep,
    engine: EngineDep,
) -> JSONResponse:
    """Store the job (before answering) and queue it for the solver.

    With an ``Idempotency-Key``, a repeat of the same body returns the same job; another body
    with the same key is refused (422).
    """
    key, correlation_id = request.headers.get("Idempotency-Key"), current_context().get("correlation_id")

    def create(s: Session) -> Created:  # on the writer's thread
        job_id = new_job_id()
        start = StartCalibration(
            job_id=job_id,
            poses=None if body.poses is None else tuple(tuple(p) for p in body.poses),
            plan=body.plan,
            seed=body.seed,
            settle_s=body.settle_s,
        )
        job = JobRow(
            id=job_id,
            cell_id=settings.cell_id,
            status="queued",
            job_order=body.job_order,
            equipment=body.equipment,
            blade_serial=body.blade_serial,
            request=start.model_dump(mode="json"),
            poses_total=body.plan if body.poses is None else len(body.poses),
            message="queued",
            idempotency_key=key,
            correlation_id=correlation_id,
        )
        s.add(job)
        s.flush()
        out = job_out(job)
        return Created(202, out, out["href"], {"Retry-After": str(settings.gateway_retry_after_s)})

    digest = body_digest(body.model_dump_json().encode())
    response = await run_once_queued(request, writer, db, principal, digest, create)
    engine.kick()
    return response


@router.get(
    "/{job_id}",
    operation_id="getCalibrationJob",
    response_model=CalibrationJob,
    summary="Get a calibration job",
    responses=problem_responses(401, 403, 404),
)
async def get_job(job_id: str, db: DbDep, _: Annotated[Principal, Depends(require("read"))]) -> JSONResponse:
    """Status, progress, timestamps, error and the result link of one job."""
    # The MES polls this: one Core read (read_by_id) and the dict as JSON (job_out writes what the
    # response model would), without the ORM or a second pass through the model.
    row = await read_by_id(db, JobRow.__table__, job_id, "calibration job")
    return JSONResponse(job_out(cast(JobColumns, row)))


#: An ISO 8601 timestamp with a zone (``Z`` or ``±hh:mm``).
ISO_ZONED = r"^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}(:\d{2}(\.\d{1,6})?)?(Z|[+-]\d{2}:\d{2})$"


def _zoned(text: str) -> datetime:
    """``text`` (matching :data:`ISO_ZONED`) as an aware datetime (400 problem if it is no date)."""
    try:
        return datetime.fromisoformat(text)
    except ValueError:
        raise ProblemError("bad-timestamp", 400, f"{text!r} is not a valid timestamp") from None


@router.get(
    "",
    operation_id="listCalibrationJobs",
    response_model=CalibrationJobPage,
    summary="List calibration jobs",
    responses=problem_responses(400, 401, 403, 422),
)
def list_jobs(
    db: DbDep,
    _: Annotated[Principal, Depends(require("read"))],
    status: Annotated[list[JobStatus] | None, Query(description="Only jobs in these states.")] = None,
    job_order: Annotated[str | None, Query(max_length=128)] = None,
    equipment: Annotated[str | None, Query(max_length=128)] = None,
    blade_serial: Annotated[str | None, Query(max_length=128)] = None,
    created_after: Annotated[
        str | None, Query(pattern=ISO_ZONED, description="ISO 8601 with a zone.")
    ] = None,
    created_before: Annotated[
        str | None, Query(pattern=ISO_ZONED, description="ISO 8601 with a zone.")
    ] = None,
    limit: Annotated[int, Query(ge=1, le=100)] = 20,
    cursor: Annotated[
        str | None, Query(max_length=200, description="next_cursor of the previous page.")
    ] = None,
) -> dict[str, Any]:
    """Jobs newest first, filtered; follow ``next_cursor`` for older ones."""
    query = select(JobRow).order_by(JobRow.seq.desc()).limit(limit + 1)
    if status:
        query = query.where(JobRow.status.in_(status))
    for column, value in (
        (JobRow.job_order, job_order),
        (JobRow.equipment, equipment),
        (JobRow.blade_serial, blade_serial),
    ):
        if value is not None:
            query = query.where(column == value)
    for text, after in ((created_after, True), (created_before, False)):
        if text is not None:
            bound = _zoned(text)
            query = query.where(JobRow.created_at > bound if after else JobRow.created_at < bound)
    if cursor is not None:
        query = query.where(JobRow.seq < decode_cursor(cursor))
    with db.session() as s:
        rows = list(s.scalars(query))
    page = rows[:limit]
    next_cursor = encode_cursor(page[-1].seq) if len(rows) > limit else None
    return {"items": [job_out(j) for j in page], "next_cursor": next_cursor}


@router.get(
    "/{job_id}/observations",
    operation_id="listCalibrationJobObservations",
    response_model=ObservationList,
    summary="The measured poses of a job",
    responses=problem_responses(401, 403, 404),
)
def list_observations(
    job_id: str, db: DbDep, _: Annotated[Principal, Depends(require("read"))]
) -> dict[str, Any]:
    """Every pose of the job's latest attempt: fitted sphere centre in {S} (mm) and point count."""
    with db.session() as s:
        job = _load(s, job_id)
        rows = s.scalars(
            select(Observation)
            .where(Observation.job_seq == job.seq, Observation.attempt == job.attempts)
            .order_by(Observation.pose_index)
        )
        items = [
            {
                "attempt": o.attempt,
                "pose_index": o.pose_index,
                "centre_S": None if o.centre_x is None else (o.centre_x, o.centre_y, o.centre_z),
                "n_points": o.n_points,
                "message": o.message,
                "stamp": o.stamp.isoformat(),
            }
            for o in rows
        ]
    return {"items": items}


@router.post(
    "/{job_id}/cancel",
    operation_id="cancelCalibrationJob",
    status_code=202,
    response_model=CalibrationJob,
    summary="Cancel a calibration job",
    responses={
        202: {"description": "Cancelled (queued) or cancelling (running)."},
        **problem_responses(401, 403, 404, 409, 422),
    },
)
def cancel_job(
    job_id: str,
    request: Request,
    principal: Annotated[Principal, Depends(require("operate"))],
    db: DbDep,
    engine: EngineDep,
) -> JSONResponse:
    """A queued job is cancelled at once; a running one becomes ``cancelling`` until the solver stops.

    Cancelling a job that has ended is a 409 conflict.
    """
    with db.session() as s:
        current = _load(s, job_id)
        if current.status in FINAL_STATUSES:
            raise ProblemError("job-finished", 409, f"job {job_id} has already ended ({current.status})")

    def create(s: Session) -> Created:
        job = engine.cancel(job_id)
        assert job is not None
        out = job_out(job)
        return Created(202, out, out["href"])

    return run_once(request, db, principal, body_digest(job_id.encode()), create)
