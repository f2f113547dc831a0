"""initial schema: jobs, observations, artifacts, api keys, idempotency

Revision ID: 0001
Revises: (none)
Create Date: 2026-12-13 08:05:12.215849
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

import services.gateway.db.models

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Apply this revision."""
    op.create_table(
        "api_keys",
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("name", sa.String(length=128), nullable=False),
        sa.Column("key_sha256", sa.String(length=64), nullable=False),
        sa.Column("scopes", sa.JSON(), nullable=False),
        sa.Column("revoked", sa.Boolean(), nullable=False),
        sa.Column("created_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id"),
    )
    with op.batch_alter_table("api_keys", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_api_keys_key_sha256"), ["key_sha256"], unique=True)

    op.create_table(
        "artifacts",
        sa.Column("seq", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("id", sa.String(length=64), nullable=False),
        sa.Column("kind", sa.String(length=16), nullable=False),
        sa.Column("name", sa.String(length=128), nullable=False),
        sa.Column("sha256", sa.String(length=64), nullable=False),
        sa.Column("size_bytes", sa.Integer(), nullable=False),
        sa.Column("media_type", sa.String(length=64), nullable=False),
        sa.Column("summary", sa.JSON(), nullable=False),
        sa.Column("created_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("seq"),
        sa.UniqueConstraint("kind", "name"),
    )
    with op.batch_alter_table("artifacts", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_artifacts_id"), ["id"], unique=True)
        batch_op.create_index(batch_op.f("ix_artifacts_kind"), ["kind"], unique=False)

    op.create_table(
        "calibration_jobs",
        sa.Column("seq", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("id", sa.String(length=64), nullable=False),
        sa.Column("cell_id", sa.String(length=64), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("job_order", sa.String(length=128), nullable=False),
        sa.Column("equipment", sa.String(length=128), nullable=False),
        sa.Column("blade_serial", sa.String(length=128), nullable=True),
        sa.Column("request", sa.JSON(), nullable=False),
        sa.Column("phase", sa.String(length=16), nullable=True),
        sa.Column("poses_done", sa.Integer(), nullable=False),
        sa.Column("poses_total", sa.Integer(), nullable=True),
        sa.Column("message", sa.Text(), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("error", sa.JSON(), nullable=True),
        sa.Column("calibration_cell", sa.String(length=64), nullable=True),
        sa.Column("calibration_version", sa.Integer(), nullable=True),
        sa.Column("dataset", sa.Text(), nullable=True),
        sa.Column("idempotency_key", sa.String(length=255), nullable=True),
        sa.Column("created_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column("started_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.Column("updated_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column("finished_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("seq"),
    )
    with op.batch_alter_table("calibration_jobs", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_calibration_jobs_blade_serial"), ["blade_serial"], unique=False)
        batch_op.create_index(batch_op.f("ix_calibration_jobs_equipment"), ["equipment"], unique=False)
        batch_op.create_index(batch_op.f("ix_calibration_jobs_id"), ["id"], unique=True)
        batch_op.create_index(batch_op.f("ix_calibration_jobs_job_order"), ["job_order"], unique=False)
        batch_op.create_index(batch_op.f("ix_calibration_jobs_status"), ["status"], unique=False)

    op.create_table(
        "idempotency_records",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("principal", sa.String(length=32), nullable=False),
        sa.Column("key", sa.String(length=255), nullable=False),
        sa.Column("operation", sa.String(length=255), nullable=False),
        sa.Column("body_sha256", sa.String(length=64), nullable=False),
        sa.Column("status_code", sa.Integer(), nullable=False),
        sa.Column("body", sa.JSON(), nullable=False),
        sa.Column("location", sa.Text(), nullable=True),
        sa.Column("created_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id"),
        sa.UniqueConstraint("principal", "key"),
    )
    op.create_table(
        "observations",
        sa.Column("id", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("job_seq", sa.Integer(), nullable=False),
        sa.Column("attempt", sa.Integer(), nullable=False),
        sa.Column("pose_index", sa.Integer(), nullable=False),
        sa.Column("centre_x", sa.Float(), nullable=True),
        sa.Column("centre_y", sa.Float(), nullable=True),
        sa.Column("centre_z", sa.Float(), nullable=True),
        sa.Column("n_points", sa.Integer(), nullable=True),
        sa.Column("message", sa.Text(), nullable=False),
        sa.Column("stamp", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(["job_seq"], ["calibration_jobs.seq"], ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id"),
        sa.UniqueConstraint("job_seq", "attempt", "pose_index"),
    )
    with op.batch_alter_table("observations", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_observations_job_seq"), ["job_seq"], unique=False)


def downgrade() -> None:
    """Undo this revision."""
    with op.batch_alter_table("observations", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_observations_job_seq"))

    op.drop_table("observations")
    op.drop_table("idempotency_records")
    with op.batch_alter_table("calibration_jobs", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_calibration_jobs_status"))
        batch_op.drop_index(batch_op.f("ix_calibration_jobs_job_order"))
        batch_op.drop_index(batch_op.f("ix_calibration_jobs_id"))
        batch_op.drop_index(batch_op.f("ix_calibration_jobs_equipment"))
        batch_op.drop_index(batch_op.f("ix_calibration_jobs_blade_serial"))

    op.drop_table("calibration_jobs")
    with op.batch_alter_table("artifacts", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_artifacts_kind"))
        batch_op.drop_index(batch_op.f("ix_artifacts_id"))

    op.drop_table("artifacts")
    with op.batch_alter_table("api_keys", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_api_keys_key_sha256"))

    op.drop_table("api_keys")
