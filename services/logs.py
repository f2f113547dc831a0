"""Logging of every grindcell process: one JSON object per line, with job and correlation ids.

The ids live in context variables: :func:`log_context` sets them for a block (a request handler,
a job), every record logged inside carries them, and the bus forwards them with each request
(a Zenoh attachment, see :mod:`services.bus.rpc`), so the gateway's request, the solver's job and
the adapters' moves and scans share one ``correlation_id``. :class:`CorrelationMiddleware` takes
an HTTP request's ``X-Correlation-ID`` (or makes one), runs the request in its context (so the
bus requests the request makes carry it) and echoes it.

``format="auto"`` writes JSON unless stderr is a terminal (then plain text for people).
"""

from __future__ import annotations

import json
import logging
import re
import sys
import uuid
from collections.abc import Awaitable, Callable, Iterable, Iterator, MutableMapping
from contextlib import contextmanager
from contextvars import ContextVar
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final, Literal

LogFormat = Literal["auto", "json", "text"]
#: The ids a record can carry, in output order.
CONTEXT_IDS: Final = ("job_id", "correlation_id")
_IDS: Final[dict[str, ContextVar[str | None]]] = {n: ContextVar(n, default=None) for n in CONTEXT_IDS}
#: The HTTP header carrying the correlation id in and out of the gateway.
CORRELATION_HEADER: Final = "x-correlation-id"
_log = logging.getLogger(__name__)


def current_context() -> dict[str, str]:
    """The ids set now (only those that are set)."""
    return {name: value for name, var in _IDS.items() if (value := var.get()) is not None}


@contextmanager
def log_context(**ids: str | None) -> Iterator[None]:
    """Set ``job_id`` and/or ``correlation_id`` for the block; ``None`` leaves an id as it is."""
    unknown = set(ids) - set(CONTEXT_IDS)
    if unknown:
        raise ValueError(f"log_context: expected ids among {list(CONTEXT_IDS)}, got {sorted(unknown)}")
    tokens = [(_IDS[name], _IDS[name].set(value)) for name, value in ids.items() if value is not None]
    try:
        yield
    finally:
        for var, token in reversed(tokens):
            var.reset(token)


class _ContextFilter(logging.Filter):
    """Puts the current ids and the process's service name on every record."""

    def __init__(self, service: str) -> None:
        super().__init__()
        self.service = service

    def filter(self, record: logging.LogRecord) -> bool:
        record.service = self.service
        for name in CONTEXT_IDS:
            if not hasattr(record, name):
                setattr(record, name, _IDS[name].get())
        return True


class JsonFormatter(logging.Formatter):
    """``{"ts", "level", "service", "logger", "message", "job_id"?, "correlation_id"?, "exc"?}``."""

    def format(self, record: logging.LogRecord) -> str:
        """One line of JSON; ids that are not set are left out."""
        entry: dict[str, Any] = {
            "ts": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "service": getattr(record, "service", None),
            "logger": record.name,
            "message": record.getMessage(),
        }
        for name in CONTEXT_IDS:
            if (value := getattr(record, name, None)) is not None:
                entry[name] = value
        if record.exc_info:
            entry["exc"] = self.formatException(record.exc_info)
        return json.dumps(entry, ensure_ascii=False)


class _TextFormatter(logging.Formatter):
    """Time, level, logger, message, then the ids that are set."""

    def format(self, record: logging.LogRecord) -> str:
        ids = " ".join(f"{n}={v}" for n in CONTEXT_IDS if (v := getattr(record, n, None)) is not None)
        line = super().format(record)
        return f"{line} [{ids}]" if ids else line


def process_service() -> str:
    """This process's service name: ``services.<name>`` run with ``-m``, or ``grindcell-<name>``."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if spec is not None and spec.name.startswith("services."):
        return spec.name.split(".")[1]
    return Path(sys.argv[0]).name.removeprefix("grindcell-") or "grindcell"


def setup_logging(level: str, fmt: LogFormat = "auto", service: str | None = None) -> None:
    """Replace the root logger's handlers with one on stderr in ``fmt`` at ``level``."""
    handler = logging.StreamHandler(sys.stderr)
    json_lines = fmt == "json" or (fmt == "auto" and not sys.stderr.isatty())
    handler.setFormatter(
        JsonFormatter() if json_lines else _TextFormatter("%(asctime)s %(levelname)s %(name)s: %(message)s")
    )
    handler.addFilter(_ContextFilter(service or process_service()))
    logging.basicConfig(level=level.upper(), handlers=[handler], force=True)


ASGIApp = Callable[
    [MutableMapping[str, Any], Callable[[], Awaitable[Any]], Callable[[Any], Awaitable[None]]],
    Awaitable[None],
]


#: A correlation id taken from a request: visible ASCII, at most 128 characters; others are replaced.
_GIVEN_ID: Final = re.compile(rb"[\x21-\x7e]{1,128}")


def correlation_id_of(headers: Iterable[tuple[bytes, bytes]]) -> str:
    """The request's ``X-Correlation-ID`` if it is a usable id, else a new one (32 hex digits)."""
    given = [value.strip() for name, value in headers if name.lower() == CORRELATION_HEADER.encode()]
    if given and _GIVEN_ID.fullmatch(given[-1]):
        return given[-1].decode("ascii")
    return uuid.uuid4().hex


class CorrelationMiddleware:
    """Pure ASGI middleware: each HTTP request runs in :func:`log_context` with its correlation id.

    The id is the request's ``X-Correlation-ID`` header (:func:`correlation_id_of`) or a new one,
    and is echoed in the response's header. Pure ASGI (not ``BaseHTTPMiddleware``), so streamed
    bodies pass through untouched and the context reaches the endpoint, sync endpoints in the
    thread pool included. An exception escaping the app is logged here, with the id, before it
    propagates. ``app.add_middleware(CorrelationMiddleware)`` wires it (the gateway wraps its
    whole stack, see :func:`services.gateway.app.create_app`).
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(
        self,
        scope: MutableMapping[str, Any],
        receive: Callable[[], Awaitable[Any]],
        send: Callable[[Any], Awaitable[None]],
    ) -> None:
        """Serve one ASGI connection; only ``http`` scopes get an id."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        correlation_id = correlation_id_of(scope.get("headers") or [])
        header = (CORRELATION_HEADER.encode(), correlation_id.encode("ascii"))

        async def send_with_id(message: Any) -> None:
            if message["type"] == "http.response.start":
                headers = [h for h in message.get("headers", []) if h[0].lower() != header[0]]
                message = {**message, "headers": [*headers, header]}
            await send(message)

        with log_context(correlation_id=correlation_id):
            try:
                await self.app(scope, receive, send_with_id)
            except Exception:
                _log.exception("%s %s failed", scope.get("method", ""), scope.get("path", ""))
                raise
