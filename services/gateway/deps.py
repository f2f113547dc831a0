"""Shared pieces of the routes: the app's objects as typed dependencies, calibration ids,
representations.

The lifespan of :func:`services.gateway.app.create_app` creates the gateway's objects once; a
route names what it uses by a type alias (``db: DbDep``, ``settings: SettingsDep``, …) and
FastAPI hands it over. Only this module knows where the app keeps them.
"""

from __future__ import annotations

import base64
import binascii
from datetime import datetime, timedelta
from typing import Annotated, Any, Protocol

from fastapi import Depends, Request
from sqlalchemy import Engine, FromClause, Row, select
from starlette.concurrency import run_in_threadpool

from services.gateway.api_models import CalibrationRefOut
from services.gateway.auth import KeyCache
from services.gateway.blobs import BlobStore
from services.gateway.cellbus import CellBus
from services.gateway.computed import ComputedOnce
from services.gateway.db import CalibrationJob, Database
from services.gateway.db.models import FINAL_STATUSES
from services.gateway.jobs import JobEngine
from services.gateway.metrics import Metrics
from services.gateway.offload import Offload
from services.gateway.problems import ProblemError
from services.gateway.registrations import RegistrationEngine
from services.gateway.settings import GatewaySettings
from services.gateway.writer import Writer
from services.store import CalibrationStore

API = "/v1"
#: The largest row ``seq`` a cursor may name: SQLite's and PostgreSQL's ``BIGINT``.
MAX_CURSOR_SEQ = 2**63 - 1


def get_settings(request: Request) -> GatewaySettings:
    """The running gateway's settings."""
    settings: GatewaySettings = request.app.state.settings
    return settings


def get_db(request: Request) -> Database:
    """The gateway's database."""
    db: Database = request.app.state.db
    return db


def get_store(request: Request) -> CalibrationStore:
    """The calibration store."""
    store: CalibrationStore = request.app.state.store
    return store


def get_engine(request: Request) -> JobEngine:
    """The calibration-job engine."""
    engine: JobEngine = request.app.state.engine
    return engine


def get_registrations(request: Request) -> RegistrationEngine:
    """The blade-registration engine."""
    engine: RegistrationEngine = request.app.state.registrations
    return engine


def get_blobs(request: Request) -> BlobStore:
    """The content-addressed files (uploads, robot targets)."""
    blobs: BlobStore = request.app.state.blobs
    return blobs


def get_bus(request: Request) -> CellBus:
    """The cell's bus."""
    bus: CellBus = request.app.state.bus
    return bus


def get_computed(request: Request) -> ComputedOnce:
    """The answers computed once (reports, comparisons)."""
    computed: ComputedOnce = request.app.state.computed
    return computed


def get_writer(request: Request) -> Writer:
    """The gateway's one database writer."""
    writer: Writer = request.app.state.writer
    return writer


def get_keys(request: Request) -> KeyCache:
    """The API-key cache."""
    keys: KeyCache = request.app.state.keys
    return keys


def get_metrics(request: Request) -> Metrics:
    """The app's Prometheus metrics."""
    metrics: Metrics = request.app.state.metrics
    return metrics


def get_offload(request: Request) -> Offload:
    """The bounded worker turns for CPU-heavy request work."""
    offload: Offload = request.app.state.offload
    return offload


SettingsDep = Annotated[GatewaySettings, Depends(get_settings)]
DbDep = Annotated[Database, Depends(get_db)]
StoreDep = Annotated[CalibrationStore, Depends(get_store)]
EngineDep = Annotated[JobEngine, Depends(get_engine)]
RegistrationsDep = Annotated[RegistrationEngine, Depends(get_registrations)]
BlobsDep = Annotated[BlobStore, Depends(get_blobs)]
BusDep = Annotated[CellBus, Depends(get_bus)]
ComputedDep = Annotated[ComputedOnce, Depends(get_computed)]
WriterDep = Annotated[Writer, Depends(get_writer)]
KeysDep = Annotated[KeyCache, Depends(get_keys)]
MetricsDep = Annotated[Metrics, Depends(get_metrics)]
OffloadDep = Annotated[Offload, Depends(get_offload)]


def _row_by_id(engine: Engine, table: FromClause, key: str) -> Row[Any] | None:
    with engine.connect() as conn:
        return conn.execute(select(table).where(table.c.id == key)).one_or_none()


async def read_by_id(db: Database, table: FromClause, key: str, what: str) -> Row[Any]:
    """The row of ``table`` whose ``id`` is ``key``: one Core read, on the event loop with SQLite
    (:attr:`Database.loop_engine`: cheaper than a thread hop, never waits for a writer in WAL
    mode), else in the thread pool. A 404 problem naming ``what`` when there is none.

    For the resources the MES polls; the row's columns carry the ORM attributes' names.
    """
    if db.loop_engine is not None:
        row = _row_by_id(db.loop_engine, table, key)
    else:
        row = await run_in_threadpool(_row_by_id, db.engine, table, key)
    if row is None:
        raise ProblemError("not-found", 404, f"{what} {key!r} does not exist")
    return row


def calibration_id(cell_id: str, version: int) -> str:
    """The REST id of a stored calibration: ``<cell>:v<version>``."""
    return f"{cell_id}:v{version}"


def parse_calibration_id(value: str) -> tuple[str, int]:
    """``(cell_id, version)`` of a calibration id (404 problem if malformed)."""
    cell, sep, version = value.rpartition(":v")
    if not sep or not cell or not version.isdigit() or len(version) > 9:
        raise ProblemError("not-found", 404, f"no calibration {value!r} (ids look like 'cell1:v3')")
    return cell, int(version)


def calibration_ref(cell_id: str, version: int) -> CalibrationRefOut:
    """A link to a stored calibration."""
    cid = calibration_id(cell_id, version)
    return CalibrationRefOut(id=cid, cell_id=cell_id, version=version, href=f"{API}/calibrations/{cid}")


def iso(stamp: datetime) -> str:
    """``stamp`` as ISO 8601 the way the response models write it (UTC as ``Z``), so an answer
    built here reads the same as one validated through its model."""
    text = stamp.isoformat()
    return text.removesuffix("+00:00") + "Z" if stamp.utcoffset() == timedelta(0) else text


def iso_or_none(stamp: datetime | None) -> str | None:
    """:func:`iso` of ``stamp``, or None."""
    return None if stamp is None else iso(stamp)


class JobColumns(Protocol):
    """What :func:`job_out` reads: an ORM row or a Core row of ``calibration_jobs``."""

    id: str
    cell_id: str
    status: str
    job_order: str
    equipment: str
    blade_serial: str | None
    phase: str | None
    poses_done: int
    poses_total: int | None
    message: str
    attempts: int
    error: dict[str, Any] | None
    calibration_cell: str | None
    calibration_version: int | None
    idempotency_key: str | None
    correlation_id: str | None
    created_at: datetime
    started_at: datetime | None
    updated_at: datetime
    finished_at: datetime | None


def job_out(job: JobColumns) -> dict[str, Any]:
    """The JSON representation of a job resource (from its ORM row or a Core row)."""
    total = job.poses_total
    done = job.poses_done
    fraction = 1.0 if job.status == "succeeded" else (min(done / total, 1.0) if total else 0.0)
    result = None
    report = None
    if job.calibration_cell is not None and job.calibration_version is not None:
        ref = calibration_ref(job.calibration_cell, job.calibration_version)
        result = ref.model_dump(mode="json")
        report = f"{ref.href}/report"
    return {
        "id": job.id,
        "href": f"{API}/calibration-jobs/{job.id}",
        "cell_id": job.cell_id,
        "status": job.status,
        "job_order": job.job_order,
        "equipment": job.equipment,
        "blade_serial": job.blade_serial,
        "progress": {
            "phase": job.phase,
            "poses_done": done,
            "poses_total": total,
            "fraction": fraction,
            "message": job.message,
        },
        "attempts": job.attempts,
        "error": job.error,
        "result": result,
        "report": report,
        "idempotency_key": job.idempotency_key,
        "correlation_id": job.correlation_id,
        "created_at": iso(job.created_at),
        "started_at": iso_or_none(job.started_at),
        "updated_at": iso(job.updated_at),
        "finished_at": iso_or_none(job.finished_at),
    }


def is_final(job: CalibrationJob) -> bool:
    """Whether ``job`` has ended."""
    return job.status in FINAL_STATUSES


def encode_cursor(seq: int) -> str:
    """An opaque cursor after row ``seq``."""
    return base64.urlsafe_b64encode(f"seq:{seq}".encode()).decode().rstrip("=")


def decode_cursor(cursor: str) -> int:
    """The row ``seq`` of a cursor (422 problem if it is not one this API returns, or names a row
    past :data:`MAX_CURSOR_SEQ`, which no database integer holds)."""
    try:
        text = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)).decode()
        kind, _, value = text.partition(":")
        if kind != "seq" or not value.isascii() or not value.isdigit() or len(value) > 19:
            raise ValueError(text)
        seq = int(value)
    except (ValueError, binascii.Error, UnicodeDecodeError):
        raise ProblemError("bad-cursor", 422, "cursor: not a cursor this API returned") from None
    if seq > MAX_CURSOR_SEQ:
        raise ProblemError(
            "bad-cursor", 422, f"cursor: names row {seq}, past the last possible {MAX_CURSOR_SEQ}"
        )
    return seq
