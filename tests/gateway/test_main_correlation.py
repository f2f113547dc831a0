"""Correlation ids through the gateway: an HTTP request's ``X-Correlation-ID`` (or a new one) is
echoed, is on the log records written while the request is served (a 500's included), and rides
on the bus requests it makes to the services."""

from __future__ import annotations

import io
import json
import logging
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fake_bus import FakeBus, LocalCell
from fastapi.testclient import TestClient
from gateway_helpers import ADMIN_KEY, open_gateway, settings_for

from schemas.motion import RobotState, StateRequest
from schemas.topics import Topics
from services.bus import BusSettings, Route, bus_session
from services.bus.rpc import serve
from services.cell.ports import free_base_port
from services.gateway.app import create_app
from services.logs import current_context, setup_logging

STATE = "/v1/cells/cell1/robot/state"
log = logging.getLogger("grindcell.test.bus")


class RecordingBus(FakeBus):
    """A fake bus that logs each robot-state read and keeps the log context it was made in."""

    def __init__(self, archive: Path, *, fail: bool = False) -> None:
        super().__init__(archive)
        self.contexts: list[dict[str, str]] = []
        self.fail = fail

    def robot_state(self) -> RobotState:
        self.contexts.append(current_context())
        log.info("reading the robot state")
        if self.fail:
            raise RuntimeError("the adapter's reply was garbled")
        return super().robot_state()


@pytest.fixture
def captured() -> Iterator[io.StringIO]:
    """JSON logs of service ``gateway`` into a buffer (the root logger restored after)."""
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    setup_logging("INFO", "json", "gateway")
    buffer = io.StringIO()
    root.handlers[0].setStream(buffer)  # type: ignore[attr-defined]
    yield buffer
    root.handlers[:], root.level = saved[0], saved[1]


def _records(buffer: io.StringIO, message: str) -> list[dict[str, Any]]:
    lines = [json.loads(line) for line in buffer.getvalue().splitlines()]
    return [r for r in lines if r["message"].startswith(message)]


@pytest.fixture
def recording(tmp_path: Path) -> Iterator[tuple[TestClient, RecordingBus]]:
    bus = RecordingBus(tmp_path / "runs")
    for gateway in open_gateway(tmp_path, bus):
        yield gateway.client, bus


def test_a_given_id_is_echoed_logged_and_passed_to_the_bus(
    recording: tuple[TestClient, RecordingBus], captured: io.StringIO
) -> None:
    client, bus = recording
    answer = client.get(STATE, headers={"X-API-Key": ADMIN_KEY, "X-Correlation-ID": "mes-order-4711"})
    assert answer.status_code == 200
    assert answer.headers["x-correlation-id"] == "mes-order-4711"
    assert bus.contexts == [{"correlation_id": "mes-order-4711"}]
    records = _records(captured, "reading the robot state")
    assert [(r["service"], r["correlation_id"]) for r in records] == [("gateway", "mes-order-4711")]


def test_without_a_usable_header_each_request_gets_a_new_id(
    recording: tuple[TestClient, RecordingBus], captured: io.StringIO
) -> None:
    client, bus = recording
    plain = client.get(STATE, headers={"X-API-Key": ADMIN_KEY})
    odd = client.get(STATE, headers={"X-API-Key": ADMIN_KEY, "X-Correlation-ID": "has spaces in it"})
    long = client.get(STATE, headers={"X-API-Key": ADMIN_KEY, "X-Correlation-ID": "x" * 129})
    ids = [r.headers["x-correlation-id"] for r in (plain, odd, long)]
    assert all(re.fullmatch(r"[0-9a-f]{32}", i) for i in ids) and len(set(ids)) == 3
    assert [c["correlation_id"] for c in bus.contexts] == ids
    assert [r["correlation_id"] for r in _records(captured, "reading the robot state")] == ids


def test_errors_carry_the_id_too(recording: tuple[TestClient, RecordingBus]) -> None:
    client, _ = recording
    unknown = client.get("/v1/nowhere", headers={"X-API-Key": ADMIN_KEY, "X-Correlation-ID": "c-404"})
    assert unknown.status_code == 404 and unknown.headers["x-correlation-id"] == "c-404"
    no_key = client.get(STATE, headers={"X-Correlation-ID": "c-401"})
    assert no_key.status_code == 401 and no_key.headers["x-correlation-id"] == "c-401"


def test_an_unexpected_error_answers_500_with_the_id_and_logs_it(
    tmp_path: Path, captured: io.StringIO
) -> None:
    bus = RecordingBus(tmp_path / "runs", fail=True)
    app = create_app(settings_for(tmp_path), lambda _: bus)
    with TestClient(app, raise_server_exceptions=False) as client:
        answer = client.get(STATE, headers={"X-API-Key": ADMIN_KEY, "X-Correlation-ID": "c-500"})
    assert answer.status_code == 500
    assert answer.headers["content-type"].startswith("application/problem+json")
    assert answer.headers["x-correlation-id"] == "c-500"
    error_id = answer.json()["error_id"]
    assert re.fullmatch(r"err-[0-9a-f]{16}", error_id) and error_id in answer.json()["detail"]
    assert "garbled" not in answer.text and "RuntimeError" not in answer.text  # no exception text out
    failed = _records(captured, f"unexpected error {error_id} on GET {STATE}")
    assert len(failed) == 1 and failed[0]["correlation_id"] == "c-500"
    assert "the adapter's reply was garbled" in failed[0]["exc"]


def test_the_id_reaches_a_service_over_zenoh(tmp_path: Path) -> None:
    """The real :class:`~services.gateway.cellbus.ZenohCellBus`: the robot adapter's handler runs
    in the log context of the MES's request."""
    endpoint = f"tcp/127.0.0.1:{free_base_port(1)}"
    seen: list[dict[str, str]] = []
    cell = LocalCell()

    def state(frame: Any) -> tuple[RobotState, dict[str, Any]]:
        seen.append(current_context())
        return cell.state(), {}

    settings = settings_for(tmp_path).model_copy(update={"connect": (endpoint,), "shared_memory": False})
    with bus_session(BusSettings(listen=(endpoint,), shared_memory=False)) as robot:
        queryable, _ = serve(robot, Route(Topics("cell1").robot_state, (StateRequest,), state))
        try:
            with TestClient(create_app(settings)) as client:
                time.sleep(0.3)
                answer = client.get(STATE, headers={"X-API-Key": ADMIN_KEY, "X-Correlation-ID": "mes-77"})
        finally:
            queryable.undeclare()
    assert answer.status_code == 200, answer.text
    assert answer.headers["x-correlation-id"] == "mes-77"
    assert seen == [{"correlation_id": "mes-77"}]
