"""API keys with scopes ``read`` < ``operate`` < ``admin``, stored as SHA-256 digests.

A request names its key in ``X-API-Key``. No key, or one the gateway does not know (or revoked),
is ``401``; a known key without the scope the operation needs is ``403``. Keys are 256-bit random,
so one SHA-256 (not a slow KDF) is their stored form and the cost of checking one; a key's row is
cached in memory for :data:`KEY_CACHE_S` (at most :data:`KEY_CACHE_SIZE` keys).
"""

from __future__ import annotations

import hashlib
import secrets
import threading
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Literal, get_args

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader
from sqlalchemy import select
from starlette.concurrency import run_in_threadpool

from services.gateway.db import ApiKey, Database
from services.gateway.problems import ProblemError

Scope = Literal["read", "operate", "admin"]
SCOPES: tuple[Scope, ...] = get_args(Scope)
#: Each scope and the scopes it includes.
_IMPLIED: dict[str, frozenset[str]] = {
    "read": frozenset({"read"}),
    "operate": frozenset({"read", "operate"}),
    "admin": frozenset(SCOPES),
}
KEY_PREFIX = "gck_"
#: How long a key lookup is reused, s.
KEY_CACHE_S = 5.0
#: Most keys remembered (unknown ones included) before the cache starts over.
KEY_CACHE_SIZE = 10_000

#: Where :class:`~services.gateway.guards.ApiKeyFirst` leaves a request's principal (``request.state``).
PRINCIPAL_STATE = "principal"
#: The challenge of a 401 answer.
CHALLENGE = {"WWW-Authenticate": 'ApiKey header="X-API-Key"'}

api_key_header = APIKeyHeader(name="X-API-Key", auto_error=False, description="An API key of the gateway.")


@dataclass(frozen=True)
class Principal:
    """Who is calling: the key's id, name and effective scopes."""

    key_id: str
    name: str
    scopes: frozenset[str]


def key_digest(key: str) -> str:
    """The stored form of ``key``: hex SHA-256 (keys are 256-bit random, so no salt is needed)."""
    return hashlib.sha256(key.encode()).hexdigest()


def effective_scopes(scopes: list[str]) -> frozenset[str]:
    """Every scope ``scopes`` grant, implied ones included."""
    out: set[str] = set()
    for s in scopes:
        out |= _IMPLIED.get(s, frozenset())
    return frozenset(out)


def new_key() -> tuple[str, str]:
    """A fresh key id and secret key."""
    return secrets.token_hex(8), KEY_PREFIX + secrets.token_urlsafe(32)


def register_key(db: Database, name: str, scopes: list[str], key: str | None = None) -> tuple[ApiKey, str]:
    """Store a key with ``scopes`` (a fresh secret unless ``key`` is given); the row and the secret.

    Registering a secret already known returns the existing row.
    """
    unknown = sorted(set(scopes) - set(SCOPES))
    if unknown or not scopes:
        raise ValueError(f"scopes: expected some of {list(SCOPES)}, got {scopes}")
    key_id, secret = new_key()
    secret = key or secret
    with db.session() as s:
        existing = s.scalar(select(ApiKey).where(ApiKey.key_sha256 == key_digest(secret)))
        if existing is not None:
            return existing, secret
        row = ApiKey(id=key_id, name=name, key_sha256=key_digest(secret), scopes=sorted(set(scopes)))
        s.add(row)
    return row, secret


class KeyCache:
    """Recently seen keys by digest, for :data:`KEY_CACHE_S`; cleared when a key changes.

    A key revoked through this gateway stops working at once; one revoked in the database by
    another process within :data:`KEY_CACHE_S`.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._seen: dict[str, tuple[float, Principal | None]] = {}

    def cached(self, digest: str) -> tuple[bool, Principal | None]:
        """``(True, principal)`` if ``digest`` was looked up less than :data:`KEY_CACHE_S` ago
        (principal None: unknown or revoked), else ``(False, None)``; no database access."""
        with self._lock:
            hit = self._seen.get(digest)
        if hit is not None and time.monotonic() - hit[0] < KEY_CACHE_S:
            return True, hit[1]
        return False, None

    def lookup(self, db: Database, digest: str) -> Principal | None:
        """The principal of ``digest`` (None: unknown or revoked), from the cache or the database."""
        known, principal = self.cached(digest)
        if known:
            return principal
        now = time.monotonic()
        with db.session() as s:
            row = s.scalar(select(ApiKey).where(ApiKey.key_sha256 == digest))
            found = (
                None
                if row is None or row.revoked
                else Principal(row.id, row.name, effective_scopes(row.scopes))
            )
        with self._lock:
            if len(self._seen) > KEY_CACHE_SIZE:
                self._seen.clear()
            self._seen[digest] = (now, found)
        return found

    def clear(self) -> None:
        """Forget every key (after a key was created or revoked)."""
        with self._lock:
            self._seen.clear()


async def authenticate(request: Request, key: str | None) -> Principal:
    """The principal of ``key`` (raises the 401 problem): the one
    :class:`~services.gateway.guards.ApiKeyFirst` found for the request before its body was read,
    else looked up here.

    A key seen within :data:`KEY_CACHE_S` is answered from memory on the event loop; only a
    cache miss reads the database, in the thread pool.
    """
    found = getattr(request.state, PRINCIPAL_STATE, None)
    if isinstance(found, Principal):
        return found
    challenge = CHALLENGE
    if not key:
        raise ProblemError("unauthenticated", 401, "an API key is required in X-API-Key", challenge)
    cache: KeyCache = request.app.state.keys
    digest = key_digest(key)
    known, principal = cache.cached(digest)
    if not known:
        principal = await run_in_threadpool(cache.lookup, request.app.state.db, digest)
    if principal is None:
        raise ProblemError("unauthenticated", 401, "the API key is unknown or revoked", challenge)
    return principal


def require(scope: Scope) -> Callable[..., Awaitable[Principal]]:
    """A dependency that authenticates and checks ``scope`` (403 problem if missing)."""

    async def dependency(request: Request, key: str | None = Depends(api_key_header)) -> Principal:
        principal = await authenticate(request, key)
        if scope not in principal.scopes:
            raise ProblemError(
                "forbidden", 403, f"the API key {principal.name!r} lacks the {scope!r} scope", required=scope
            )
        return principal

    return dependency
