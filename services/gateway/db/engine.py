"""The engine: SQLite in WAL mode with ``synchronous=FULL`` (a committed job survives a power cut),
or any SQLAlchemy URL (PostgreSQL); the schema is brought up to date with Alembic at start.

A :class:`Database` remembers what it opened: the SQLite file's device and inode, and a boot row
it writes (:meth:`Database.mark_boot`). :meth:`Database.identity_problem` says when the file was
deleted or replaced under the running gateway, which ``/readyz`` reports;
:meth:`Database.checked_identity` is the same check remembered for a short while, which every
write request pays (:class:`services.gateway.guards.WritesNeedTheDatabase`).
"""

from __future__ import annotations

import os
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker

from services.gateway.db.models import GatewayBoot

MIGRATIONS = Path(__file__).with_name("migrations")


def _sqlite_pragmas(dbapi_connection: Any, record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=FULL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=10000")
    cursor.close()


def make_engine(url: str, **options: Any) -> Engine:
    """An engine for ``url``; SQLite connections get WAL, ``synchronous=FULL``, foreign keys."""
    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 10.0}, **options)
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    return create_engine(url, pool_pre_ping=True)


def alembic_config(url: str) -> Config:
    """Alembic's configuration for ``url`` (no ini file: the script location is this package's)."""
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def migrate(url: str) -> None:
    """Upgrade the database at ``url`` to the newest migration."""
    command.upgrade(alembic_config(url), "head")


class Database:
    """An engine and its session factory; :meth:`session` commits or rolls back."""

    def __init__(self, url: str) -> None:
        if url.startswith("sqlite:///"):
            Path(url.removeprefix("sqlite:///")).parent.mkdir(parents=True, exist_ok=True)
        migrate(url)
        self.url = url
        #: The SQLite file (None for a server database) and its (device, inode) when opened.
        sqlite = url.startswith("sqlite:///")
        self.file: Path | None = Path(url.removeprefix("sqlite:///")) if sqlite else None
        self._inode = _inode(self.file)
        #: The id of the row :meth:`mark_boot` wrote (None before).
        self.boot_id: str | None = None
        #: :meth:`checked_identity`'s last answer and when it was found (monotonic).
        self._checked: tuple[float, str | None] | None = None
        self._checking = threading.Lock()
        self.engine = make_engine(url)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        #: SQLite only: one connection of its own for point reads on the event loop (a polled
        #: job). Such a read takes ~0.1 ms and, in WAL mode, never waits for a writer, which is
        #: cheaper than a hop to the thread pool; having its own connection, it never waits for
        #: the pool the threads share either. None for a server database (reads go to threads).
        self.loop_engine: Engine | None = (
            make_engine(url, pool_size=1, max_overflow=0) if url.startswith("sqlite") else None
        )

    @contextmanager
    def session(self) -> Iterator[Session]:
        """A session in a transaction: committed on success, rolled back on an exception."""
        with self._sessions() as session, session.begin():
            yield session

    def mark_boot(self) -> str:
        """Write this start's boot row; its id (also :attr:`boot_id`)."""
        boot = uuid.uuid4().hex
        with self.session() as s:
            s.add(GatewayBoot(id=boot))
        self.boot_id = boot
        return boot

    def identity_problem(self) -> str | None:
        """Why the database is not the one opened at start (file gone or replaced, boot row
        missing), or None."""
        if self.file is not None:
            now = _inode(self.file)
            if now is None:
                return f"the database file {self.file} is gone"
            if now != self._inode:
                return f"the database file {self.file} was replaced"
        if self.boot_id is not None:
            with self.session() as s:
                if s.get(GatewayBoot, self.boot_id) is None:
                    return f"the database {self.name} lost the row written at start"
        return None

    @property
    def name(self) -> str:
        """The database as a log line names it: the SQLite file, or the URL without its password."""
        return (
            str(self.file) if self.file is not None else self.engine.url.render_as_string(hide_password=True)
        )

    def checked_identity(self, max_age_s: float) -> str | None:
        """:meth:`identity_problem`, found at most ``max_age_s`` ago (one check at a time); a
        database that does not answer is a problem too (its error named)."""
        with self._checking:
            now = time.monotonic()
            if self._checked is None or now - self._checked[0] > max_age_s:
                try:
                    found = self.identity_problem()
                except Exception as exc:
                    found = f"the database {self.name} does not answer: {type(exc).__name__}"
                self._checked = (now, found)
            return self._checked[1]

    def dispose(self) -> None:
        """Close the pools' connections."""
        self.engine.dispose()
        if self.loop_engine is not None:
            self.loop_engine.dispose()


def _inode(file: Path | None) -> tuple[int, int] | None:
    try:
        st = os.stat(file) if file is not None else None
    except FileNotFoundError:
        return None
    return None if st is None else (st.st_dev, st.st_ino)
