"""registrations

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-13 08:23:41.174213
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

import services.gateway.db.models

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Apply this revision."""
    op.create_table(
        "registrations",
        sa.Column("seq", sa.Integer(), autoincrement=True, nullable=False),
        sa.Column("id", sa.String(length=64), nullable=False),
        sa.Column("cell_id", sa.String(length=64), nullable=False),
        sa.Column("status", sa.String(length=16), nullable=False),
        sa.Column("job_order", sa.String(length=128), nullable=False),
        sa.Column("equipment", sa.String(length=128), nullable=False),
        sa.Column("blade_serial", sa.String(length=128), nullable=True),
        sa.Column("request", sa.JSON(), nullable=False),
        sa.Column("calibration_cell", sa.String(length=64), nullable=False),
        sa.Column("calibration_version", sa.Integer(), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("message", sa.Text(), nullable=False),
        sa.Column("outcome", sa.JSON(), nullable=True),
        sa.Column("outputs", sa.JSON(), nullable=True),
        sa.Column("error", sa.JSON(), nullable=True),
        sa.Column("idempotency_key", sa.String(length=255), nullable=True),
        sa.Column("created_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column("started_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.Column("updated_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=False),
        sa.Column("finished_at", services.gateway.db.models.UtcDateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("seq"),
    )
    with op.batch_alter_table("registrations", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_registrations_blade_serial"), ["blade_serial"], unique=False)
        batch_op.create_index(batch_op.f("ix_registrations_equipment"), ["equipment"], unique=False)
        batch_op.create_index(batch_op.f("ix_registrations_id"), ["id"], unique=True)
        batch_op.create_index(batch_op.f("ix_registrations_job_order"), ["job_order"], unique=False)
        batch_op.create_index(batch_op.f("ix_registrations_status"), ["status"], unique=False)


def downgrade() -> None:
    """Undo this revision."""
    with op.batch_alter_table("registrations", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_registrations_status"))
        batch_op.drop_index(batch_op.f("ix_registrations_job_order"))
        batch_op.drop_index(batch_op.f("ix_registrations_id"))
        batch_op.drop_index(batch_op.f("ix_registrations_equipment"))
        batch_op.drop_index(batch_op.f("ix_registrations_blade_serial"))

    op.drop_table("registrations")
