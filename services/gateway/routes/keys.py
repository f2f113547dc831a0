"""``/v1/api-keys`` (admin): create (the secret is shown once), list, revoke."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Depends, Request
from fastapi.responses import JSONResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from services.gateway.api_models import ApiKeyCreate, ApiKeyList, ApiKeyOut
from services.gateway.auth import Principal, key_digest, new_key, require
from services.gateway.db import ApiKey
from services.gateway.deps import API, DbDep, KeysDep
from services.gateway.idempotency import Created, body_digest, run_once
from services.gateway.problems import ProblemError, problem_responses

router = APIRouter(prefix=f"{API}/api-keys", tags=["api keys"])


def key_out(row: ApiKey) -> dict[str, Any]:
    """The JSON representation of a key (never its secret)."""
    out = ApiKeyOut(
        id=row.id, name=row.name, scopes=row.scopes, revoked=row.revoked, created_at=row.created_at
    )
    return out.model_dump(mode="json")


@router.post(
    "",
    operation_id="createApiKey",
    status_code=201,
    response_model=ApiKeyOut,
    summary="Create an API key",
    responses=problem_responses(400, 401, 403, 422),
)
def create_key(
    body: ApiKeyCreate,
    request: Request,
    db: DbDep,
    principal: Annotated[Principal, Depends(require("admin"))],
) -> JSONResponse:
    """A new key with ``scopes``; the secret is in the ``X-Api-Key-Secret`` header of this answer
    only, and stored only hashed. A replay with the same Idempotency-Key returns the same key id
    without the secret.
    """

    def create(s: Session) -> Created:
        key_id, secret = new_key()
        row = ApiKey(
            id=key_id, name=body.name, key_sha256=key_digest(secret), scopes=sorted(set(body.scopes))
        )
        s.add(row)
        s.flush()
        return Created(201, key_out(row), f"{API}/api-keys/{key_id}", {"X-Api-Key-Secret": secret})

    return run_once(request, db, principal, body_digest(body.model_dump_json().encode()), create)


@router.get(
    "",
    operation_id="listApiKeys",
    response_model=ApiKeyList,
    summary="List API keys",
    responses=problem_responses(401, 403),
)
def list_keys(db: DbDep, _: Annotated[Principal, Depends(require("admin"))]) -> dict[str, Any]:
    """Every key (never the secrets)."""
    with db.session() as s:
        return {"items": [key_out(r) for r in s.scalars(select(ApiKey).order_by(ApiKey.created_at))]}


@router.post(
    "/{key_id}/revoke",
    operation_id="revokeApiKey",
    response_model=ApiKeyOut,
    summary="Revoke an API key",
    responses=problem_responses(401, 403, 404, 422),
)
def revoke_key(
    key_id: str,
    request: Request,
    db: DbDep,
    keys: KeysDep,
    principal: Annotated[Principal, Depends(require("admin"))],
) -> JSONResponse:
    """The key stops working at once (401 from then on)."""

    def create(s: Session) -> Created:
        row = s.get(ApiKey, key_id)
        if row is None:
            raise ProblemError("not-found", 404, f"no API key {key_id!r}")
        row.revoked = True
        keys.clear()
        return Created(200, key_out(row))

    return run_once(request, db, principal, body_digest(key_id.encode()), create)
