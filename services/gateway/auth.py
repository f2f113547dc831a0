"""API keys with scopes ``read`` < ``operate`` < ``admin``, stored as SHA-256 digests.

A request names its key in ``X-API-Key``. No key, or one the gateway does not know (or revoked),
is ``401``; a known key without the scope the operation needs is ``403``.
"""

from __future__ import annotations

import hashlib
import secrets
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

from fastapi import Depends, Request
from fastapi.security import APIKeyHeader
from sqlalchemy import select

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


def authenticate(request: Request, key: str | None) -> Principal:
    """The principal of ``key`` (raises the 401 problem)."""
    challenge = {"WWW-Authenticate": 'ApiKey header="X-API-Key"'}
    if not key:
        raise ProblemError("unauthenticated", 401, "an API key is required in X-API-Key", challenge)
    db: Database = request.app.state.db
    with db.session() as s:
        row = s.scalar(select(ApiKey).where(ApiKey.key_sha256 == key_digest(key)))
        if row is None or row.revoked:
            raise ProblemError("unauthenticated", 401, "the API key is unknown or revoked", challenge)
        return Principal(row.id, row.name, effective_scopes(row.scopes))


def require(scope: Scope) -> Callable[..., Principal]:
    """A dependency that authenticates and checks ``scope`` (403 problem if missing)."""

    def dependency(request: Request, key: str | None = Depends(api_key_header)) -> Principal:
        principal = authenticate(request, key)
        if scope not in principal.scopes:
            raise ProblemError(
                "forbidden", 403, f"the API key {principal.name!r} lacks the {scope!r} scope", required=scope
            )
        return principal

    return dependency
