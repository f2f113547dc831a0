"""The gateway's view of the cell's bus: submit, cancel and query jobs, presence, robot state, events.

:class:`ZenohCellBus` is the production implementation; it forwards the solver's progress and
result events (each with its payload as sent and signature: :class:`JobEvent`) and the services'
liveliness changes to one ``on_event`` callable, in order, from a single worker thread (Zenoh
callbacks only enqueue).
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import zenoh

from schemas.jobs import (
    CancelCalibration,
    JobAck,
    JobStatus,
    ProgressEvent,
    QueryCalibration,
    ResultEvent,
    StartCalibration,
)
from schemas.motion import RobotState, StateRequest
from schemas.path_transform import PathTransformReply, PathTransformRequest
from schemas.topics import Topics
from services.bus import BusSettings, CodecError, decode, request, zenoh_config
from services.bus.rpc import QUEUE_DEPTH, drain
from services.bus.session import close_session, undeclare_all
from services.bus.signing import Signed, mac_of

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Presence:
    """A service's liveliness token appeared (``alive``) or went."""

    service: str
    alive: bool


@dataclass(frozen=True)
class JobEvent:
    """A progress or result event as received: the message, and its payload as sent with the
    signature that came with it (checked against the job's dispatch token by the engine)."""

    message: ProgressEvent | ResultEvent
    signed: Signed


BusEvent = JobEvent | Presence


class CellBus(Protocol):
    """What the gateway needs of the bus."""

    def submit(self, start: StartCalibration) -> JobAck:
        """Hand a job to the solver (``BusError`` if it is absent, ``RemoteError`` if refused)."""
        ...

    def cancel(self, job_id: str) -> JobAck:
        """Ask the solver to stop ``job_id``."""
        ...

    def job_status(self, job_id: str) -> JobStatus:
        """Ask the solver where ``job_id`` is (``BusError`` if it does not answer)."""
        ...

    def connected(self) -> bool:
        """Does this process have a link to the bus now (a router or a peer)?"""
        ...

    def transform(
        self, message: PathTransformRequest, arrays: Mapping[str, np.ndarray]
    ) -> PathTransformReply:
        """Ask the path transformer for a registration and path (``BusError``/``RemoteError``)."""
        ...

    def live_services(self) -> list[str]:
        """The services present now, sorted."""
        ...

    def robot_state(self) -> RobotState:
        """The robot adapter's readings."""
        ...

    def listen(self, on_event: Callable[[BusEvent], None]) -> None:
        """Deliver events to ``on_event`` from now on (liveliness history first)."""
        ...

    def close(self) -> None:
        """Leave the bus."""
        ...


class ZenohCellBus:
    """:class:`CellBus` over a Zenoh session opened from ``settings``."""

    def __init__(self, settings: BusSettings, transform_timeout_s: float = 300.0) -> None:
        self._settings = settings
        self._transform_timeout_s = transform_timeout_s
        self._topics = Topics(settings.cell_id)
        self._session = zenoh.open(zenoh_config(settings))
        self._entities: list[Any] = []
        self._alive: set[str] = set()
        self._lock = threading.Lock()
        self._events: queue.Queue[BusEvent | None] = queue.Queue()
        self._worker: threading.Thread | None = None

    def submit(self, start: StartCalibration) -> JobAck:
        reply = request(
            self._session, self._topics.calibration_job, start, (JobAck,), self._settings.request_timeout_s
        )
        ack: JobAck = reply.message
        return ack

    def cancel(self, job_id: str) -> JobAck:
        msg = CancelCalibration(job_id=job_id)
        reply = request(
            self._session, self._topics.calibration_job, msg, (JobAck,), self._settings.request_timeout_s
        )
        ack: JobAck = reply.message
        return ack

    def job_status(self, job_id: str) -> JobStatus:
        msg = QueryCalibration(job_id=job_id)
        reply = request(
            self._session, self._topics.calibration_job, msg, (JobStatus,), self._settings.request_timeout_s
        )
        status: JobStatus = reply.message
        return status

    def connected(self) -> bool:
        info = self._session.info
        return bool(info.routers_zid()) or bool(info.peers_zid())

    def transform(
        self, message: PathTransformRequest, arrays: Mapping[str, np.ndarray]
    ) -> PathTransformReply:
        key = self._topics.path_transform
        timeout = self._transform_timeout_s
        reply = request(
            self._session, key, message, (PathTransformReply,), timeout, arrays=arrays, token=message.token
        )
        answer: PathTransformReply = reply.message
        return answer

    def live_services(self) -> list[str]:
        with self._lock:
            return sorted(self._alive)

    def robot_state(self) -> RobotState:
        msg = StateRequest(request_id="gateway-state")
        reply = request(
            self._session, self._topics.robot_state, msg, (RobotState,), self._settings.request_timeout_s
        )
        state: RobotState = reply.message
        return state

    def _enqueue(self, cls: type[ProgressEvent] | type[ResultEvent]) -> Callable[[zenoh.Sample], None]:
        def put(sample: zenoh.Sample) -> None:
            payload = sample.payload.to_bytes()
            try:
                message = decode(payload, (cls,)).message
            except CodecError as exc:
                log.warning("%s: ignored an event: %s", sample.key_expr, exc)
                return
            self._events.put(JobEvent(message, Signed(payload, mac_of(sample.attachment))))

        return put

    def _presence(self, sample: zenoh.Sample) -> None:
        try:
            service = self._topics.service_of(str(sample.key_expr))
        except ValueError:
            return
        alive = sample.kind == zenoh.SampleKind.PUT
        with self._lock:
            (self._alive.add if alive else self._alive.discard)(service)
        self._events.put(Presence(service, alive))

    def listen(self, on_event: Callable[[BusEvent], None]) -> None:
        def work() -> None:
            while (event := self._events.get()) is not None:
                try:
                    on_event(event)
                except Exception:
                    log.exception("handling %r failed", event)

        self._worker = threading.Thread(target=work, name="gateway-events", daemon=True)
        self._worker.start()
        topics = self._topics
        for key, cls in (
            (topics.calibration_progress, ProgressEvent),
            (topics.calibration_result, ResultEvent),
        ):
            sub = self._session.declare_subscriber(key, zenoh.handlers.FifoChannel(QUEUE_DEPTH))
            drain(sub.handler, self._enqueue(cls), f"gateway-{cls.__name__}")
            self._entities.append(sub)
        live = self._session.liveliness().declare_subscriber(
            topics.alive_any, zenoh.handlers.FifoChannel(QUEUE_DEPTH), history=True
        )
        drain(live.handler, self._presence, "gateway-liveliness")
        self._entities.append(live)

    def close(self) -> None:
        undeclare_all(self._entities)
        self._events.put(None)
        if self._worker is not None:
            self._worker.join(5.0)
        close_session(self._session, self._settings.close_timeout_s)
