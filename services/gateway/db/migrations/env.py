"""Alembic environment of the gateway: online migrations only, batch mode for SQLite."""

from __future__ import annotations

from alembic import context

from services.gateway.db.engine import make_engine
from services.gateway.db.models import Base

url = context.config.get_main_option("sqlalchemy.url")
assert url is not None, "sqlalchemy.url is set by services.gateway.db.engine.alembic_config"
engine = make_engine(url)
with engine.connect() as connection:
    context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()
engine.dispose()
