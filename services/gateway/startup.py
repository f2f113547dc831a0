"""The gateway's state checked before it serves: the database opens, is writable, is the one
the data folder had. A failure is one line (:class:`StartupError`); ``python -m
services.gateway`` prints it and exits 2, as for a bad setting."""

from __future__ import annotations

from pathlib import Path

from alembic.util.exc import CommandError
from sqlalchemy.exc import SQLAlchemyError

from services.gateway.db import Database
from services.gateway.settings import GatewaySettings

#: What a previous gateway leaves in its data folder besides the database.
STATE_FOLDERS = ("calibrations", "blobs", "computed")


class StartupError(RuntimeError):
    """The gateway cannot start on its state; the message says why and what to do (one line)."""


def _holds_state(data: Path) -> list[str]:
    return [name for name in STATE_FOLDERS if (data / name).is_dir() and any((data / name).iterdir())]


def open_database(settings: GatewaySettings) -> Database:
    """Open (and migrate) the gateway's database, and write this start's boot row.

    Raises
    ------
    StartupError
        The SQLite file is missing while the data folder holds a previous gateway's files (and
        ``gateway_new_database`` is not set), or the database cannot be opened, migrated or
        written (read-only, corrupt, not a database).
    """
    url = settings.database_url
    file = Path(url.removeprefix("sqlite:///")) if url.startswith("sqlite:///") else None
    if file is not None and not file.exists() and not settings.gateway_new_database:
        found = _holds_state(settings.gateway_data_dir)
        if found:
            raise StartupError(
                f"database {file} is missing but the data folder {settings.gateway_data_dir} holds a "
                f"previous gateway's {', '.join(found)}: restore the database, or set "
                "GRINDCELL_GATEWAY_NEW_DATABASE=true to start with an empty one"
            )
    db: Database | None = None
    try:
        db = Database(url)
        db.mark_boot()
    except (SQLAlchemyError, OSError, CommandError) as exc:
        if db is not None:
            db.dispose()
        reason = str(getattr(exc, "orig", None) or exc).splitlines()[0]
        where = file if file is not None else "the configured database"
        raise StartupError(f"database {where}: cannot open and write it: {reason}") from None
    return db
