"""A service process on the bus: its queryables, subscribers and liveliness token, and shutdown.

``with ServiceHost(session, topics, "robot_adapter") as host: host.serve(route); host.wait()``
declares the token on entry, serves until SIGTERM or SIGINT, and on exit undeclares everything
(newest first, the token last) before the caller closes the session under its deadline.
"""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable
from types import FrameType, TracebackType
from typing import Any

import zenoh

from schemas.topics import Service, Topics
from services.bus.rpc import QUEUE_DEPTH, Route, drain, serve
from services.bus.session import undeclare_all
from services.logs import LogFormat, setup_logging

log = logging.getLogger(__name__)


def configure_logging(level: str, fmt: LogFormat = "auto") -> None:
    """One line per record on stderr: JSON with job and correlation ids, or text at a terminal.

    See :func:`services.logs.setup_logging`.
    """
    setup_logging(level, fmt)


class ServiceHost:
    """The bus side of one service process."""

    def __init__(self, session: zenoh.Session, topics: Topics, service: Service) -> None:
        self.session = session
        self.topics = topics
        self.service = service
        self.stopping = threading.Event()
        self._entities: list[Any] = []

    def __enter__(self) -> ServiceHost:
        # Handlers first: the launcher counts the service ready once the token is seen, and may
        # SIGTERM it before the service has reached wait() (it then died by signal, code -15).
        signal.signal(signal.SIGTERM, self._on_signal)
        signal.signal(signal.SIGINT, self._on_signal)
        self._entities.append(self.session.liveliness().declare_token(self.topics.alive(self.service)))
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stopping.set()
        undeclare_all(self._entities)
        log.info("%s: undeclared, leaving the bus", self.service)

    def serve(self, route: Route) -> None:
        """Answer queries on ``route.key`` in a worker thread."""
        queryable, _ = serve(self.session, route)
        self._entities.append(queryable)

    def on_liveliness(self, work: Callable[[zenoh.Sample], None]) -> None:
        """Call ``work`` (in a worker thread) for every token of the cell that appears or goes.

        Tokens already alive are reported first (``history=True``).
        """
        sub = self.session.liveliness().declare_subscriber(
            self.topics.alive_any, zenoh.handlers.FifoChannel(QUEUE_DEPTH), history=True
        )
        drain(sub.handler, work, f"{self.service}-liveliness")
        self._entities.append(sub)

    def wait(self) -> None:
        """Block until SIGTERM or SIGINT (or :meth:`stop`)."""
        log.info("%s: serving cell %s", self.service, self.topics.cell_id)
        while not self.stopping.wait(0.5):  # bounded, so the main thread gets to run the handlers
            pass

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        log.info("%s: %s received, stopping", self.service, signal.Signals(signum).name)
        self.stopping.set()

    def stop(self) -> None:
        """Make :meth:`wait` return."""
        self.stopping.set()
