"""RFC 9457 problem details: every error the gateway answers is ``application/problem+json``.

``type`` is a URI under :data:`TYPE_BASE` naming the kind of problem; ``title`` is fixed per kind,
``detail`` says what happened this time, ``instance`` is the request path.
"""

from __future__ import annotations

import logging
import secrets
from collections.abc import MutableMapping
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

log = logging.getLogger(__name__)

TYPE_BASE = "https://grindcell.dev/problems/"
MEDIA_TYPE = "application/problem+json"

_TITLES = {
    400: "Bad request",
    401: "Unauthenticated",
    403: "Forbidden",
    404: "Not found",
    405: "Method not allowed",
    406: "Not acceptable",
    409: "Conflict",
    413: "Content too large",
    415: "Unsupported media type",
    422: "Unprocessable content",
    500: "Internal server error",
    503: "Service unavailable",
}


class Problem(BaseModel):
    """An RFC 9457 problem document (extension members allowed)."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(examples=[f"{TYPE_BASE}not-found"])
    title: str = Field(examples=["Not found"])
    status: int = Field(examples=[404])
    detail: str = Field(examples=["calibration job cj-0f3a… does not exist"])
    instance: str | None = Field(default=None, examples=["/v1/calibration-jobs/cj-0f3a"])


def problem(kind: str, status: int, detail: str, instance: str | None = None, **extra: Any) -> dict[str, Any]:
    """A problem document of ``kind`` (the last segment of its type URI)."""
    doc: dict[str, Any] = {
        "type": TYPE_BASE + kind,
        "title": _TITLES.get(status, "Error"),
        "status": status,
        "detail": detail,
    }
    if instance is not None:
        doc["instance"] = instance
    doc.update(extra)
    return doc


class ProblemError(Exception):
    """Raised by a route to answer with a problem document."""

    def __init__(
        self, kind: str, status: int, detail: str, headers: dict[str, str] | None = None, **extra: Any
    ) -> None:
        super().__init__(detail)
        self.kind, self.status, self.detail, self.headers, self.extra = kind, status, detail, headers, extra


#: Where a request's error id is kept in its ASGI scope's ``state``.
ERROR_ID = "error_id"


def scope_state(scope: MutableMapping[str, Any]) -> dict[str, Any]:
    """The request's ``state`` (what Starlette's ``request.state`` reads and writes)."""
    state: dict[str, Any] = scope.setdefault("state", {})
    return state


def new_error_id() -> str:
    """A fresh id for one unexpected error (its answer and its log line)."""
    return "err-" + secrets.token_hex(8)


def internal_problem(error_id: str, instance: str | None) -> dict[str, Any]:
    """The answer to an unexpected error: nothing of the exception, only the id to find it by."""
    detail = f"an unexpected error occurred; the gateway's log has it under {error_id}"
    return problem("internal", 500, detail, instance, error_id=error_id)


def log_unexpected(scope: MutableMapping[str, Any], error_id: str, exc: BaseException) -> None:
    """Log an unexpected error with its id and traceback; remember the id in the request's scope."""
    scope_state(scope)[ERROR_ID] = error_id
    log.error(
        "unexpected error %s on %s %s", error_id, scope.get("method", ""), scope.get("path", ""), exc_info=exc
    )


def problem_response(doc: dict[str, Any], headers: dict[str, str] | None = None) -> JSONResponse:
    """``doc`` as a response with the problem media type."""
    return JSONResponse(doc, status_code=int(doc["status"]), media_type=MEDIA_TYPE, headers=headers)


def allowed_methods(request: Request) -> list[str]:
    """Every method some route of the app serves at the request's path (Starlette names only one
    route's in a 405)."""
    methods: set[str] = set()
    for route in request.app.router.routes:
        match, _ = route.matches({**request.scope, "method": "GET"})
        if match != Match.NONE:
            methods |= getattr(route, "methods", None) or set()
    return sorted(methods)


def _kind_of(status: int) -> str:
    return _TITLES.get(status, "error").lower().replace(" ", "-")


def install(app: FastAPI) -> None:
    """Answer every error of ``app`` (raised, validation, routing, unexpected) as problem+json."""

    @app.exception_handler(ProblemError)
    async def _problem(request: Request, exc: ProblemError) -> JSONResponse:
        doc = problem(exc.kind, exc.status, exc.detail, request.url.path, **exc.extra)
        return problem_response(doc, exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [
            {
                "loc": [str(p) for p in e.get("loc", ())],
                "msg": str(e.get("msg", "")),
                "type": str(e.get("type")),
            }
            for e in exc.errors()
        ]
        first = errors[0] if errors else {"loc": [], "msg": "invalid request"}
        detail = f"{'.'.join(first['loc'])}: {first['msg']}" if first["loc"] else str(first["msg"])
        doc = problem("validation-error", 422, detail, request.url.path, errors=errors)
        return problem_response(doc)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        doc = problem(_kind_of(exc.status_code), exc.status_code, str(exc.detail), request.url.path)
        headers = dict(exc.headers) if exc.headers else {}
        if exc.status_code == 405:
            headers["Allow"] = ", ".join(allowed_methods(request))
        return problem_response(doc, headers or None)

    @app.exception_handler(MemoryError)
    async def _memory(request: Request, exc: MemoryError) -> JSONResponse:
        detail = "the request needs more memory than the gateway can give it; send less at once"
        return problem_response(problem("too-large", 413, detail, request.url.path))

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        # Starlette re-raises after this answer; services.gateway.guards.ErrorGuard keeps it
        # from the server (which would close the connection) and does not log it twice.
        error_id = new_error_id()
        log_unexpected(request.scope, error_id, exc)
        return problem_response(internal_problem(error_id, request.url.path))


#: OpenAPI ``responses`` entries for the problem statuses a route can answer.
def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """The OpenAPI description of problem answers with ``statuses``."""
    return {
        s: {
            "model": Problem,
            "description": _TITLES.get(s, "Error"),
            "content": {MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}},
        }
        for s in statuses
    }
