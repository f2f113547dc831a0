"""Structured logs: one JSON object per record with the service name and the job and
correlation ids of the context, which a bus request carries to the service that answers it."""

from __future__ import annotations

import io
import json
import logging
import socket
import sys
import time
from collections.abc import Iterator
from typing import Any

import pytest

from schemas.motion import RobotState, StateRequest
from schemas.topics import Topics
from services.bus import BusSettings, RemoteError, Route, bus_session, request
from services.bus.rpc import serve
from services.logs import JsonFormatter, current_context, log_context, setup_logging


@pytest.fixture
def captured() -> Iterator[io.StringIO]:
    """JSON logging of service ``robot_adapter`` into a buffer (the root logger restored after)."""
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    setup_logging("INFO", "json", "robot_adapter")
    buffer = io.StringIO()
    root.handlers[0].setStream(buffer)  # type: ignore[attr-defined]
    yield buffer
    root.handlers[:], root.level = saved[0], saved[1]


def _records(buffer: io.StringIO) -> list[dict[str, Any]]:
    return [json.loads(line) for line in buffer.getvalue().splitlines()]


def test_a_record_is_one_json_object_with_the_context_ids(captured: io.StringIO) -> None:
    log = logging.getLogger("grindcell.test")
    with log_context(job_id="job-7", correlation_id="c-1"):
        log.info("moving to pose %d", 3)
    log.warning("outside")
    inside, outside = _records(captured)
    assert inside["message"] == "moving to pose 3" and inside["level"] == "INFO"
    assert (inside["service"], inside["job_id"]) == ("robot_adapter", "job-7")
    assert inside["correlation_id"] == "c-1"
    assert "job_id" not in outside and outside["service"] == "robot_adapter"


def test_contexts_nest_and_unknown_ids_are_refused() -> None:
    with log_context(correlation_id="outer"), log_context(job_id="j"):
        assert current_context() == {"job_id": "j", "correlation_id": "outer"}
    assert current_context() == {}
    with pytest.raises(ValueError, match="expected ids among"), log_context(user="x"):
        pass


def test_exceptions_are_kept_in_the_record() -> None:
    try:
        raise RuntimeError("scanner gone")
    except RuntimeError:
        record = logging.LogRecord("x", logging.ERROR, __file__, 1, "failed", None, sys.exc_info())
    entry = json.loads(JsonFormatter().format(record))
    assert "RuntimeError: scanner gone" in entry["exc"]


def test_the_bus_carries_the_ids_to_the_handler(captured: io.StringIO) -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{probe.getsockname()[1]}"
    topics = Topics("logs")
    seen: list[dict[str, str]] = []

    def state(frame: Any) -> tuple[RobotState, dict[str, Any]]:
        seen.append(current_context())
        raise RuntimeError("no robot here")

    with (
        bus_session(BusSettings(listen=(endpoint,), shared_memory=False)) as server,
        bus_session(BusSettings(connect=(endpoint,), shared_memory=False)) as client,
    ):
        queryable, _ = serve(server, Route(topics.robot_state, (StateRequest,), state))
        time.sleep(0.3)
        with log_context(job_id="job-9", correlation_id="mes-42"), pytest.raises(RemoteError):
            request(client, topics.robot_state, StateRequest(request_id="r1"), (RobotState,), 2.0)
        with pytest.raises(RemoteError):
            request(client, topics.robot_state, StateRequest(request_id="r2"), (RobotState,), 2.0)
        queryable.undeclare()
    assert seen == [{"job_id": "job-9", "correlation_id": "mes-42"}, {"correlation_id": "r2"}]
    failures = [r for r in _records(captured) if r["message"].endswith("handler failed on r1")]
    assert [(r["job_id"], r["correlation_id"]) for r in failures] == [("job-9", "mes-42")]
