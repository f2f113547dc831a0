"""The gateway's database: models, the engine (SQLite WAL + synchronous=FULL, or PostgreSQL), migrations."""

from services.gateway.db.engine import Database, migrate
from services.gateway.db.models import (
    ApiKey,
    Artifact,
    Base,
    CalibrationJob,
    IdempotencyRecord,
    JobStatus,
    Observation,
    Registration,
)

__all__ = [
    "ApiKey",
    "Artifact",
    "Base",
    "CalibrationJob",
    "Database",
    "IdempotencyRecord",
    "JobStatus",
    "Observation",
    "Registration",
    "migrate",
]
