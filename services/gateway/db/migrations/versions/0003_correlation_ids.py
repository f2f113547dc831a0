"""correlation ids of jobs and registrations

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-13 11:20:00.000000
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    """Apply this revision."""
    for table in ("calibration_jobs", "registrations"):
        with op.batch_alter_table(table, schema=None) as batch_op:
            batch_op.add_column(sa.Column("correlation_id", sa.String(length=128), nullable=True))


def downgrade() -> None:
    """Undo this revision."""
    for table in ("registrations", "calibration_jobs"):
        with op.batch_alter_table(table, schema=None) as batch_op:
            batch_op.drop_column("correlation_id")
