"""SQLAlchemy 2 models of the gateway: jobs, observations, registrations, uploads, API keys, idempotency.

Timestamps are timezone-aware UTC. Every schema change is an Alembic migration under
``services/gateway/db/migrations``; the models and the migrations are checked against each other
by a test.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, Literal, get_args

from sqlalchemy import JSON, DateTime, Float, ForeignKey, Integer, String, Text, UniqueConstraint
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship
from sqlalchemy.types import TypeDecorator

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelling", "cancelled"]
JOB_STATUSES: tuple[JobStatus, ...] = get_args(JobStatus)
#: States a job never leaves.
FINAL_STATUSES: frozenset[str] = frozenset({"succeeded", "failed", "cancelled"})
#: States in which the solver holds the job.
ACTIVE_STATUSES: frozenset[str] = frozenset({"running", "cancelling"})
#: States a registration never leaves.
REGISTRATION_FINAL_STATUSES: frozenset[str] = frozenset({"succeeded", "failed", "refused"})


def utcnow() -> datetime:
    """Now, timezone-aware UTC."""
    return datetime.now(UTC)


class UtcDateTime(TypeDecorator[datetime]):
    """A timestamp stored as UTC and read back timezone-aware (SQLite drops the zone)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is not None and value.tzinfo is None:
            raise ValueError("timestamps must be timezone-aware")
        return None if value is None else value.astimezone(UTC)

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        return None if value is None else value.replace(tzinfo=UTC) if value.tzinfo is None else value


class Base(DeclarativeBase):
    """Declarative base of the gateway's tables."""


class CalibrationJob(Base):
    """A calibration job as the MES submitted it, and how far it got."""

    __tablename__ = "calibration_jobs"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    cell_id: Mapped[str] = mapped_column(String(64))
    status: Mapped[str] = mapped_column(String(16), index=True)
    job_order: Mapped[str] = mapped_column(String(128), index=True)
    equipment: Mapped[str] = mapped_column(String(128), index=True)
    blade_serial: Mapped[str | None] = mapped_column(String(128), index=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON, doc="The solver's start command, as sent.")
    phase: Mapped[str | None] = mapped_column(String(16), doc="The solver's last reported state.")
    poses_done: Mapped[int] = mapped_column(Integer, default=0)
    poses_total: Mapped[int | None] = mapped_column(Integer)
    message: Mapped[str] = mapped_column(Text, default="")
    attempts: Mapped[int] = mapped_column(Integer, default=0, doc="Times it was handed to the solver.")
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, doc="RFC 9457 problem of a failure.")
    calibration_cell: Mapped[str | None] = mapped_column(String(64))
    calibration_version: Mapped[int | None] = mapped_column(Integer)
    dataset: Mapped[str | None] = mapped_column(Text, doc="Where the solver archived the run.")
    dispatch_token: Mapped[str | None] = mapped_column(
        String(128), doc="The secret of the latest dispatch: the solver signs the job's events with it."
    )
    idempotency_key: Mapped[str | None] = mapped_column(String(255))
    correlation_id: Mapped[str | None] = mapped_column(
        String(128), doc="X-Correlation-ID of the request that submitted it; its dispatch logs under it."
    )
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UtcDateTime)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime)

    observations: Mapped[list[Observation]] = relationship(
        back_populates="job", cascade="all, delete-orphan", order_by="Observation.pose_index"
    )


class Observation(Base):
    """One measured pose of a job, as the solver reported it."""

    __tablename__ = "observations"
    __table_args__ = (UniqueConstraint("job_seq", "attempt", "pose_index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_seq: Mapped[int] = mapped_column(ForeignKey("calibration_jobs.seq", ondelete="CASCADE"), index=True)
    attempt: Mapped[int] = mapped_column(Integer)
    pose_index: Mapped[int] = mapped_column(Integer)
    centre_x: Mapped[float | None] = mapped_column(Float)
    centre_y: Mapped[float | None] = mapped_column(Float)
    centre_z: Mapped[float | None] = mapped_column(Float)
    n_points: Mapped[int | None] = mapped_column(Integer)
    message: Mapped[str] = mapped_column(Text, default="")
    stamp: Mapped[datetime] = mapped_column(UtcDateTime)

    job: Mapped[CalibrationJob] = relationship(back_populates="observations")


class Registration(Base):
    """A blade registration and path transformation requested by the MES, and its outcome."""

    __tablename__ = "registrations"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    cell_id: Mapped[str] = mapped_column(String(64))
    status: Mapped[str] = mapped_column(String(16), index=True)
    job_order: Mapped[str] = mapped_column(String(128), index=True)
    equipment: Mapped[str] = mapped_column(String(128), index=True)
    blade_serial: Mapped[str | None] = mapped_column(String(128), index=True)
    request: Mapped[dict[str, Any]] = mapped_column(JSON, doc="The REST request, as accepted.")
    calibration_cell: Mapped[str] = mapped_column(String(64))
    calibration_version: Mapped[int] = mapped_column(Integer)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    message: Mapped[str] = mapped_column(Text, default="")
    outcome: Mapped[dict[str, Any] | None] = mapped_column(JSON, doc="Figures, scan, path feasibility.")
    outputs: Mapped[dict[str, str] | None] = mapped_column(JSON, doc="Output format → blob SHA-256.")
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, doc="RFC 9457 problem of a failure.")
    idempotency_key: Mapped[str | None] = mapped_column(String(255))
    correlation_id: Mapped[str | None] = mapped_column(
        String(128), doc="X-Correlation-ID of the request that asked for it; its dispatch logs under it."
    )
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(UtcDateTime)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(UtcDateTime)


class GatewayBoot(Base):
    """One row per gateway start: ``/readyz`` reads its own back to know the file is the one it opened."""

    __tablename__ = "gateway_boots"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    started_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)


class Artifact(Base):
    """An uploaded file (blade model, grinding path), stored content-addressed by SHA-256."""

    __tablename__ = "artifacts"
    __table_args__ = (UniqueConstraint("kind", "name"),)

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    kind: Mapped[str] = mapped_column(String(16), index=True)
    name: Mapped[str] = mapped_column(String(128))
    sha256: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(Integer)
    media_type: Mapped[str] = mapped_column(String(64))
    summary: Mapped[dict[str, Any]] = mapped_column(JSON, doc="What validation found (counts, extent).")
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)


class ApiKey(Base):
    """An API key: its SHA-256 (never the key), scopes, and whether it still works."""

    __tablename__ = "api_keys"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(128))
    key_sha256: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    scopes: Mapped[list[str]] = mapped_column(JSON)
    revoked: Mapped[bool] = mapped_column(default=False)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)


class IdempotencyRecord(Base):
    """The first response to a POST with an ``Idempotency-Key``, replayed for the same request."""

    __tablename__ = "idempotency_records"
    __table_args__ = (UniqueConstraint("principal", "key"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    principal: Mapped[str] = mapped_column(String(32))
    key: Mapped[str] = mapped_column(String(255))
    operation: Mapped[str] = mapped_column(String(255), doc="Method and path of the request.")
    body_sha256: Mapped[str] = mapped_column(String(64))
    status_code: Mapped[int] = mapped_column(Integer)
    body: Mapped[Any] = mapped_column(JSON)
    location: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utcnow)
