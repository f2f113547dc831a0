"""Pure ASGI guards in front of the routes: errors, the API key, the body size.

In order, outermost first (inside the correlation id's log context):

1. :class:`ErrorGuard` — an exception escaping the app is answered with a generic ``500`` problem
   carrying an error id (the id and the traceback are in the log, never the exception's text in
   the answer), and does not reach the server: uvicorn closes a keep-alive connection after an
   exception, so the client's next request on it would fail.
2. :class:`ApiKeyFirst` — every ``/v1`` request is authenticated from its ``X-API-Key`` header
   before any of its body is read (an anonymous 50 MB body was parsed before its 401); the
   principal is handed to the routes' scope checks (:func:`services.gateway.auth.require`).
3. :class:`WritesNeedTheDatabase` — a ``/v1`` write (any method but GET/HEAD/OPTIONS) is refused
   with ``503`` and a one-line detail naming the database when it is not the one opened at start
   (deleted or replaced under the gateway: a ``202`` then would be a job nobody will find), the
   check :meth:`Database.checked_identity` remembered for :data:`IDENTITY_MAX_AGE_S`.
4. :class:`BodyLimit` — the body is read here, before routing, and refused with ``413`` past the
   limit of its route: :attr:`GatewaySettings.gateway_max_upload_bytes` for the uploads,
   :attr:`GatewaySettings.gateway_max_body_bytes` for every other body.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from services.gateway.auth import CHALLENGE, PRINCIPAL_STATE, KeyCache, Principal, key_digest
from services.gateway.db import Database
from services.gateway.problems import (
    ERROR_ID,
    internal_problem,
    log_unexpected,
    new_error_id,
    problem,
    problem_response,
    scope_state,
)
from services.gateway.settings import GatewaySettings

#: The paths whose requests need an API key.
API_PREFIX = "/v1/"
#: The upload routes (``POST``), whose bodies may reach the upload limit.
UPLOAD_PATHS = frozenset(
    f"{API_PREFIX}{p}"
    for p in ("blade-models", "paths", "blade-scans", "blade-scan-registrations", "calibration-datasets")
)


#: How long a database identity check answers for the write requests that follow, s.
IDENTITY_MAX_AGE_S = 1.0
#: Methods that change nothing.
READ_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


async def _answer(scope: Scope, receive: Receive, send: Send, doc: dict[str, Any], **headers: str) -> None:
    await problem_response(doc, headers or None)(scope, receive, send)


class ErrorGuard:
    """Answer an exception that escapes ``app`` with a generic 500 and keep it from the server."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def watch(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, receive, watch)
        except Exception as exc:
            state = scope_state(scope)
            error_id = state.get(ERROR_ID)
            if error_id is None:  # not answered by the app's handler: log and answer here
                error_id = new_error_id()
                log_unexpected(scope, error_id, exc)
                if not started:
                    await _answer(scope, receive, send, internal_problem(error_id, scope.get("path")))


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers") or []:
        if key.lower() == name:
            text: str = value.decode("latin-1")
            return text
    return None


class ApiKeyFirst:
    """Authenticate every ``/v1`` request from its headers alone (401 before any body is read).

    ``db`` gives the gateway's database once the lifespan has opened it.
    """

    def __init__(self, app: ASGIApp, keys: KeyCache, db: Callable[[], Database]) -> None:
        self.app, self.keys, self.db = app, keys, db

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not scope["path"].startswith(API_PREFIX):
            await self.app(scope, receive, send)
            return
        key = _header(scope, b"x-api-key")
        principal: Principal | None = None
        if key:
            digest = key_digest(key)
            known, principal = self.keys.cached(digest)
            if not known:
                principal = await run_in_threadpool(self.keys.lookup, self.db(), digest)
        if principal is None:
            why = "the API key is unknown or revoked" if key else "an API key is required in X-API-Key"
            doc = problem("unauthenticated", 401, why, scope["path"])
            await _answer(scope, receive, send, doc, **CHALLENGE)
            return
        scope_state(scope)[PRINCIPAL_STATE] = principal
        await self.app(scope, receive, send)


class WritesNeedTheDatabase:
    """Refuse ``/v1`` writes with ``503`` while the database is not the one opened at start.

    ``db`` gives the gateway's database once the lifespan has opened it.
    """

    def __init__(self, app: ASGIApp, db: Callable[[], Database]) -> None:
        self.app, self.db = app, db

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or not scope["path"].startswith(API_PREFIX)
            or scope.get("method") in READ_METHODS
        ):
            await self.app(scope, receive, send)
            return
        why = await run_in_threadpool(self.db().checked_identity, IDENTITY_MAX_AGE_S)
        if why is not None:
            doc = problem("database-unavailable", 503, f"writes are refused: {why}", scope["path"])
            await _answer(scope, receive, send, doc, **{"Retry-After": "30"})
            return
        await self.app(scope, receive, send)


class BodyLimit:
    """Read the request body before routing; ``413`` past the route's limit, declared or streamed."""

    def __init__(self, app: ASGIApp, settings: GatewaySettings) -> None:
        self.app, self.settings = app, settings

    def limit(self, scope: Scope) -> int:
        """The most body bytes the request's route takes."""
        if scope.get("method") == "POST" and scope["path"].rstrip("/") in UPLOAD_PATHS:
            return self.settings.gateway_max_upload_bytes
        return self.settings.gateway_max_body_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit(scope)
        declared = _header(scope, b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await self._too_large(scope, receive, send, limit, f"the body is {declared} bytes")
            return
        chunks: list[bytes] = []
        size, more = 0, True
        while more:
            message = await receive()
            if message["type"] != "http.request":  # the client left
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                await self._too_large(scope, receive, send, limit, "the body exceeds the limit")
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    @staticmethod
    async def _too_large(scope: Scope, receive: Receive, send: Send, limit: int, what: str) -> None:
        detail = f"{what}; the limit of {scope.get('method', '')} {scope['path']} is {limit} bytes"
        doc = problem("too-large", 413, detail, scope["path"], limit=limit)
        await _answer(scope, receive, send, doc, Connection="close")
