"""Clients of a running cell: following and submitting calibration jobs, requesting path transforms."""

from __future__ import annotations

import logging
import queue
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import zenoh

from schemas.jobs import JobAck, ProgressEvent, ResultEvent, StartCalibration
from schemas.path_transform import PathTransformReply, PathTransformRequest
from schemas.topics import Topics
from services.bus import BusError, CodecError, Frame, decode, request
from services.bus.rpc import QUEUE_DEPTH, drain
from services.bus.signing import new_token

log = logging.getLogger(__name__)


class JobFollower:
    """Subscribes to a cell's progress and result events (before a job is submitted)."""

    def __init__(self, session: zenoh.Session, topics: Topics) -> None:
        self._events: queue.Queue[ProgressEvent | ResultEvent] = queue.Queue()
        self._subs: list[Any] = []
        kinds = ((topics.calibration_progress, ProgressEvent), (topics.calibration_result, ResultEvent))
        for key, cls in kinds:
            sub = session.declare_subscriber(key, zenoh.handlers.FifoChannel(QUEUE_DEPTH))
            drain(sub.handler, self._receiver(cls), f"follow-{cls.__name__}")
            self._subs.append(sub)

    def _receiver(self, cls: type[ProgressEvent] | type[ResultEvent]) -> Callable[[zenoh.Sample], None]:
        def put(sample: zenoh.Sample) -> None:
            try:
                self._events.put(decode(sample.payload.to_bytes(), (cls,)).message)
            except CodecError as exc:
                log.warning("%s: ignored an event: %s", sample.key_expr, exc)

        return put

    def wait(
        self, job_id: str, timeout_s: float, on_progress: Callable[[ProgressEvent], None] | None = None
    ) -> ResultEvent:
        """The result event of ``job_id``, passing its progress events to ``on_progress``.

        Raises
        ------
        BusError
            No result within ``timeout_s`` of the last event.
        """
        while True:
            try:
                event = self._events.get(timeout=timeout_s)
            except queue.Empty:
                raise BusError(f"job {job_id}: no progress or result for {timeout_s:g} s") from None
            if event.job_id != job_id:
                continue
            if isinstance(event, ResultEvent):
                return event
            if on_progress is not None:
                on_progress(event)

    def close(self) -> None:
        """Undeclare the subscriptions."""
        for sub in self._subs:
            sub.undeclare()
        self._subs.clear()


def submit(session: zenoh.Session, topics: Topics, job: StartCalibration, timeout_s: float = 5.0) -> JobAck:
    """Submit ``job`` to the solver; its acknowledgement (``RemoteError`` if refused)."""
    ack: JobAck = request(session, topics.calibration_job, job, (JobAck,), timeout_s).message
    return ack


def transform(
    session: zenoh.Session,
    topics: Topics,
    message: PathTransformRequest,
    timeout_s: float = 120.0,
    arrays: Mapping[str, np.ndarray] | None = None,
) -> Frame[PathTransformReply]:
    """Ask the path transformer for a registration and path transform; the reply frame (its
    arrays: ``q`` (N, n) rad and ``T_B_E`` (N, 4, 4) mm). ``RemoteError`` if it refused the request.

    The request carries a fresh secret (unless ``message`` has one) and only a reply signed with it
    that names the request is taken (``UnverifiedReply`` if only forged ones came)."""
    if message.token is None:
        message = message.model_copy(update={"token": new_token()})
    reply: Frame[PathTransformReply] = request(
        session,
        topics.path_transform,
        message,
        (PathTransformReply,),
        timeout_s,
        arrays=arrays,
        token=message.token,
    )
    return reply
