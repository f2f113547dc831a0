"""per-dispatch tokens of jobs; the gateway's boot rows

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-17 01:20:00.000000
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from services.gateway.db.models import UtcDateTime

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Apply this revision."""
    with op.batch_alter_table("calibration_jobs", schema=None) as batch_op:
        batch_op.add_column(sa.Column("dispatch_token", sa.String(length=128), nullable=True))
    op.create_table(
        "gateway_boots",
        sa.Column("id", sa.String(length=32), nullable=False),
        sa.Column("started_at", UtcDateTime(timezone=True), nullable=False),
        sa.PrimaryKeyConstraint("id"),
    )


def downgrade() -> None:
    """Undo this revision."""
    op.drop_table("gateway_boots")
    with op.batch_alter_table("calibration_jobs", schema=None) as batch_op:
        batch_op.drop_column("dispatch_token")
