"""Persistence: migrations equal the models, SQLite pragmas, content-addressed blobs."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import text

from services.gateway.blobs import BlobStore
from services.gateway.db import Base, CalibrationJob, Database
from services.gateway.db.models import utcnow


def test_migrations_match_the_models(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'g.sqlite3'}")
    with db.engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == []
    db.dispose()


def test_sqlite_is_wal_with_full_sync_and_keeps_zones(tmp_path: Path) -> None:
    db = Database(f"sqlite:///{tmp_path / 'g.sqlite3'}")
    with db.session() as s:
        assert s.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert s.execute(text("PRAGMA synchronous")).scalar() == 2  # FULL
        s.add(CalibrationJob(id="j", cell_id="c", status="queued", job_order="o", equipment="e", request={}))
    with db.session() as s:
        job = s.query(CalibrationJob).one()
        assert job.created_at.tzinfo is not None and abs((utcnow() - job.created_at).total_seconds()) < 60
    db.dispose()
    # A second open of the same file (a restart) migrates nothing and sees the row.
    again = Database(f"sqlite:///{tmp_path / 'g.sqlite3'}")
    with again.session() as s:
        assert s.query(CalibrationJob).count() == 1
    again.dispose()


def test_blobs_are_content_addressed_and_checked(tmp_path: Path) -> None:
    blobs = BlobStore(tmp_path / "b")
    sha = blobs.put(b"hello")
    assert sha == hashlib.sha256(b"hello").hexdigest()
    assert blobs.put(b"hello") == sha and blobs.get(sha) == b"hello"
    assert not list((tmp_path / "b").rglob(".tmp-*"))
    blobs.path(sha).write_bytes(b"tampered")
    with pytest.raises(ValueError, match="content changed"):
        blobs.get(sha)
    with pytest.raises(ValueError, match="64 lowercase hex"):
        blobs.path("../etc")
