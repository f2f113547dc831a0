"""``Idempotency-Key`` on POSTs: the same key with the same request replays the first response.

The key is scoped to the calling API key. The request is identified by its method, path and the
SHA-256 of its canonical body; the same key with a different request is refused with ``422``
(``idempotency-key-reused``). The first response is recorded in the transaction that created the
resource, so a replay can never name a resource that does not exist.
"""

from __future__ import annotations

import asyncio
import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fastapi import Request
from fastapi.responses import JSONResponse
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from services.gateway.auth import Principal
from services.gateway.db import Database, IdempotencyRecord
from services.gateway.problems import ProblemError
from services.gateway.writer import Writer

HEADER = "Idempotency-Key"
MAX_KEY_LENGTH = 255


@dataclass(frozen=True)
class Created:
    """What a POST produced: status, JSON body, ``Location`` and other headers."""

    status: int
    body: Any
    location: str | None = None
    headers: dict[str, str] | None = None


def body_digest(data: bytes) -> str:
    """SHA-256 of a request's body bytes (canonical JSON for parsed bodies)."""
    return hashlib.sha256(data).hexdigest()


def _response(created: Created, replayed: bool) -> JSONResponse:
    headers = dict(created.headers or {})
    if created.location is not None:
        headers["Location"] = created.location
    if replayed:
        headers["Idempotent-Replayed"] = "true"
    return JSONResponse(created.body, status_code=created.status, headers=headers)


def _replay(record: IdempotencyRecord, operation: str, digest: str) -> JSONResponse:
    if record.operation != operation or record.body_sha256 != digest:
        raise ProblemError(
            "idempotency-key-reused",
            422,
            f"the Idempotency-Key was first used for a different request ({record.operation}); "
            "use a new key for a new request",
        )
    created = Created(record.status_code, record.body, record.location)
    return _response(created, replayed=True)


def _lookup(principal: Principal, key: str) -> Any:
    return select(IdempotencyRecord).where(
        IdempotencyRecord.principal == principal.key_id, IdempotencyRecord.key == key
    )


def _once_in(
    s: Session,
    operation: str,
    principal: Principal,
    key: str,
    digest: str,
    create: Callable[[Session], Created],
) -> JSONResponse:
    """In ``s``'s transaction: the recorded response of ``key`` again, or ``create`` and record it.

    The lookup is by the unique index on (principal, key)."""
    record = s.scalar(_lookup(principal, key))
    if record is not None:
        return _replay(record, operation, digest)
    created = create(s)
    s.add(
        IdempotencyRecord(
            principal=principal.key_id,
            key=key,
            operation=operation,
            body_sha256=digest,
            status_code=created.status,
            body=created.body,
            location=created.location,
        )
    )
    s.flush()
    return _response(created, replayed=False)


def _key(request: Request) -> str | None:
    key = request.headers.get(HEADER)
    if key is not None and (not key or len(key) > MAX_KEY_LENGTH):
        raise ProblemError("bad-idempotency-key", 400, f"{HEADER}: 1 to {MAX_KEY_LENGTH} characters")
    return key


def _replay_committed(
    db: Database, operation: str, principal: Principal, key: str, digest: str
) -> JSONResponse:
    """After an IntegrityError: a concurrent request with the same key committed first."""
    with db.session() as s:
        record = s.scalar(_lookup(principal, key))
        if record is None:
            raise LookupError(f"{HEADER} {key!r}: no record after a conflict on it")
        return _replay(record, operation, digest)


def run_once(
    request: Request, db: Database, principal: Principal, digest: str, create: Callable[[Session], Created]
) -> JSONResponse:
    """Run ``create`` in a transaction of ``db``, or replay the response recorded for the request's key."""
    key = _key(request)
    if key is None:
        with db.session() as s:
            return _response(create(s), replayed=False)
    operation = f"{request.method} {request.url.path}"
    try:
        with db.session() as s:
            return _once_in(s, operation, principal, key, digest, create)
    except IntegrityError:
        return _replay_committed(db, operation, principal, key, digest)


async def run_once_queued(
    request: Request,
    writer: Writer,
    db: Database,
    principal: Principal,
    digest: str,
    create: Callable[[Session], Created],
) -> JSONResponse:
    """:func:`run_once` through the gateway's one writer (:class:`~services.gateway.writer.Writer`
    of ``db``): the request waits for its batch's commit without holding a thread. ``create`` runs
    on the writer's thread: it must take what it needs of the request (context variables
    included) first."""
    key = _key(request)
    if key is None:
        return await asyncio.wrap_future(writer.submit(lambda s: _response(create(s), replayed=False)))
    operation = f"{request.method} {request.url.path}"
    try:
        return await asyncio.wrap_future(
            writer.submit(lambda s: _once_in(s, operation, principal, key, digest, create))
        )
    except IntegrityError:  # another gateway process on the same database committed the key first
        return _replay_committed(db, operation, principal, key, digest)
