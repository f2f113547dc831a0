"""Request/reply over Zenoh: a client call with a timeout, and queryables served by worker threads.

Zero replies (nobody declared the key, or the replier vanished) raise :class:`ServiceUnavailable`;
a replier that is there but too slow raises :class:`RequestTimeout`. A request carrying a
per-request secret (a ``token`` field, :mod:`services.bus.signing`) is answered with the reply's
HMAC in its attachment, and the caller that passes the token uses only a reply that verifies and
names its ``request_id``: a forged reply (another queryable on the key, in the development peer
mode) is logged and skipped (:class:`UnverifiedReply` if no other came). Callbacks never run user
code: each queryable's FIFO channel is drained by its own worker thread, which decodes the
request, calls the handler, replies and finalises the query (a query that is not dropped keeps
the caller waiting until its timeout).
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from schemas.bus import BusMessage, ErrorCode, ErrorReply
from services.bus.codec import Frame, decode, encode
from services.bus.errors import (
    BusError,
    CodecError,
    Refused,
    RemoteError,
    RequestTimeout,
    ServiceUnavailable,
    UnverifiedReply,
)
from services.bus.shm import ShmPool, frame_payload, pool_of
from services.bus.signing import MAC_FIELD, Signed, mac_of, sign, verify
from services.logs import CONTEXT_IDS, current_context, log_context

log = logging.getLogger(__name__)

#: Queries waiting per queryable before Zenoh blocks the transport.
QUEUE_DEPTH = 16

Reply = tuple[BusMessage, Mapping[str, np.ndarray]]
Handler = Callable[[Frame[Any]], Reply]


def request(
    session: zenoh.Session,
    key: str,
    message: BusMessage,
    reply_types: Sequence[type[BusMessage]],
    timeout_s: float,
    *,
    arrays: Mapping[str, np.ndarray] | None = None,
    cancel: zenoh.CancellationToken | None = None,
    token: str | None = None,
) -> Frame[Any]:
    """Send ``message`` to the queryable at ``key`` and decode its one reply.

    Requests and their replies use ``CongestionControl.BLOCK``: a scan is never dropped. A request
    carrying ``arrays`` goes through the session's shared-memory pool where it has one.

    With ``token`` (the secret ``message`` carries) the query goes to every queryable on the key
    and only a reply signed with ``token`` whose ``request_id`` (if it has one) is the request's is
    taken; others are logged and skipped. An error reply cannot be signed (Zenoh gives it no
    attachment): it is raised only if no verified reply came.

    Raises
    ------
    ServiceUnavailable
        No queryable answered (not declared, or gone before replying).
    RequestTimeout
        The queryable did not reply within ``timeout_s``.
    RemoteError
        The service replied with an :class:`ErrorReply`.
    UnverifiedReply
        With ``token``: replies came, none verified, and no error reply.
    CodecError
        The reply is not one of ``reply_types``.
    """
    # A signed request goes to every queryable on the key, each reply kept: a forged one must not
    # hide the service's (the default, "best matching" and one reply per key, might).
    replies = session.get(
        key,
        payload=frame_payload(message, arrays, pool_of(session)),
        timeout=timeout_s,
        congestion_control=zenoh.CongestionControl.BLOCK,
        cancellation_token=cancel,
        attachment=_context_attachment(),
        target=None if token is None else zenoh.QueryTarget.ALL,
        consolidation=None if token is None else zenoh.ConsolidationMode.NONE,
    )
    first_error: BusError | None = None
    forged = 0
    for reply in replies:
        if reply.ok is not None:
            payload = reply.ok.payload.to_bytes()
            if token is None:
                return decode(payload, reply_types)
            if verify(token, payload, mac_of(reply.ok.attachment)):
                frame = decode(payload, reply_types)
                if getattr(frame.message, "request_id", None) in (None, getattr(message, "request_id", None)):
                    return frame
            forged += 1
            log.warning(
                "%s: ignored a reply not signed with the request's token or naming another request", key
            )
            continue
        error = _error_of(key, reply.err.payload.to_bytes() if reply.err is not None else b"", timeout_s)
        if token is None:
            raise error
        first_error = first_error or error
    if first_error is not None:
        raise first_error
    if forged:
        raise UnverifiedReply(key, forged)
    raise ServiceUnavailable(key, timeout_s)


def _error_of(key: str, err: bytes, timeout_s: float) -> BusError:
    """What an error reply means: the service's :class:`ErrorReply`, a timeout or nobody there."""
    try:
        error = decode(err, (ErrorReply,)).message
    except CodecError:
        if err == b"Timeout":
            return RequestTimeout(key, timeout_s)
        return ServiceUnavailable(key, timeout_s)
    return RemoteError(key, error)


def _context_attachment(extra: Mapping[str, str] | None = None) -> bytes | None:
    """The caller's log ids (:func:`services.logs.current_context`) and ``extra`` as JSON, if any."""
    fields = {**current_context(), **(extra or {})}
    return json.dumps(fields).encode() if fields else None


def _received_context(attachment: zenoh.ZBytes | None, message: BusMessage) -> dict[str, str | None]:
    """The log ids of a request: those it was sent with, else its own ``job_id``/``request_id``."""
    ids: dict[str, str | None] = {
        "job_id": getattr(message, "job_id", None),
        "correlation_id": getattr(message, "request_id", None),
    }
    try:
        sent = json.loads(attachment.to_bytes()) if attachment is not None else {}
    except ValueError:
        sent = {}
    if isinstance(sent, dict):
        ids.update({k: str(v) for k, v in sent.items() if k in CONTEXT_IDS and v is not None})
    return ids


def _error(code: ErrorCode, message: str, request_id: str | None = None) -> bytes:
    return encode(ErrorReply(code=code, message=message, request_id=request_id))


def answer(
    query: zenoh.Query,
    request_types: Sequence[type[BusMessage]],
    handle: Handler,
    *,
    pool: ShmPool | None = None,
) -> None:
    """Serve one query: decode, handle, reply (or reply an error), and finalise it.

    A reply carrying arrays is written into shared memory from ``pool`` where it fits.

    A malformed or wrong-version request gets a ``bad-request`` reply and a logged reason; a
    :class:`Refused` a ``refused`` reply; a :class:`BusError` (a service the handler needed is
    missing) an ``unavailable`` reply; any other exception an ``internal`` reply with the
    traceback logged. Nothing propagates: the service keeps serving.
    """
    key = str(query.key_expr)
    try:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        try:
            frame = decode(payload, request_types)
        except CodecError as exc:
            log.warning("%s: rejected a request: %s", key, exc)
            query.reply_err(_error("bad-request", str(exc)))
            return
        with log_context(**_received_context(query.attachment, frame.message)):
            _reply(query, frame, handle, pool)
    except zenoh.ZError as exc:
        log.warning("%s: could not reply: %s", key, exc)
    finally:
        query.drop()


def _reply(query: zenoh.Query, frame: Frame[Any], handle: Handler, pool: ShmPool | None) -> None:
    """Handle a decoded request and reply with its result or the error it raised (see :func:`answer`)."""
    key = str(query.key_expr)
    rid = getattr(frame.message, "request_id", None)
    token = getattr(frame.message, "token", None)
    try:
        message, arrays = handle(frame)
        # A signed reply is signed over its bytes as sent: no shared memory for it.
        payload = frame_payload(message, arrays, None if isinstance(token, str) else pool)
    except Refused as exc:
        log.info("%s: refused %s: %s", key, rid, exc)
        query.reply_err(_error("refused", str(exc), rid))
        return
    except BusError as exc:
        log.warning("%s: could not serve %s: %s", key, rid, exc)
        query.reply_err(_error("unavailable", str(exc), rid))
        return
    except Exception as exc:
        log.exception("%s: handler failed on %s", key, rid)
        query.reply_err(_error("internal", f"{type(exc).__name__}: {exc}", rid))
        return
    if isinstance(token, str):
        data = bytes(payload.to_bytes() if isinstance(payload, zenoh.ZBytes) else payload)
        query.reply(query.key_expr, data, attachment=_context_attachment({MAC_FIELD: sign(token, data)}))
        return
    query.reply(query.key_expr, payload)


@dataclass(frozen=True)
class Route:
    """A queryable: its key, the request messages it takes, and the handler."""

    key: str
    request_types: tuple[type[BusMessage], ...]
    handle: Handler


def drain(handler: Any, work: Callable[[Any], None], name: str) -> threading.Thread:
    """Start a worker thread that passes every item of a Zenoh FIFO ``handler`` to ``work``.

    It ends when the channel closes (its queryable or subscriber was undeclared).
    """

    def loop() -> None:
        while True:
            try:
                item = handler.recv()
            except zenoh.ZError:
                return
            work(item)

    thread = threading.Thread(target=loop, name=name, daemon=True)
    thread.start()
    return thread


def serve(session: zenoh.Session, route: Route) -> tuple[zenoh.Queryable, threading.Thread]:
    """Declare ``route``'s queryable and the worker thread that answers it (with the session's pool)."""
    queryable = session.declare_queryable(route.key, zenoh.handlers.FifoChannel(QUEUE_DEPTH))
    pool = pool_of(session)
    worker = drain(
        queryable.handler, lambda q: answer(q, route.request_types, route.handle, pool=pool), route.key
    )
    return queryable, worker


def publish(session: zenoh.Session, key: str, message: BusMessage, *, token: str | None = None) -> Signed:
    """Publish an event reliably (``CongestionControl.BLOCK``: never dropped); the payload as sent.

    With ``token`` the payload is signed (:mod:`services.bus.signing`): its HMAC goes in the
    attachment beside the log ids.
    """
    payload = encode(message)
    mac = None if token is None else sign(token, payload)
    session.put(
        key,
        payload,
        congestion_control=zenoh.CongestionControl.BLOCK,
        attachment=_context_attachment(None if mac is None else {MAC_FIELD: mac}),
    )
    return Signed(payload, mac)
