"""Request/reply and presence between two real Zenoh peers in one process."""

from __future__ import annotations

import logging
import time
from datetime import UTC, datetime
from typing import Any

import numpy as np
import pytest
import zenoh

from schemas.scan import ScanReply, ScanRequest
from schemas.topics import Topics
from services.bus import (
    Frame,
    Refused,
    RemoteError,
    RequestTimeout,
    Route,
    ServiceHost,
    ServiceUnavailable,
    live_services,
    request,
)

T = Topics("t1")
CLOUD = np.random.default_rng(1).normal(size=(50_000, 3)).astype(np.float32)


def _scan(frame: Frame[Any]) -> tuple[ScanReply, dict[str, np.ndarray]]:
    msg = frame.message
    if msg.pitch_scale == 9.0:
        raise Refused("pitch_scale 9 is too coarse")
    if msg.pitch_scale == 8.0:
        raise ZeroDivisionError("boom")
    if msg.pitch_scale == 7.0:
        time.sleep(1.0)
    reply = ScanReply(request_id=msg.request_id, source="test", acquired=datetime.now(UTC))
    return reply, {"points": CLOUD}


def _ask(session: zenoh.Session, scale: float | None = None, timeout_s: float = 2.0) -> Frame[Any]:
    message = ScanRequest(request_id="r", pitch_scale=scale)
    return request(session, T.scanner_scan, message, (ScanReply,), timeout_s)


def test_request_reply_with_a_cloud(peers: Any) -> None:
    server, client, _ = peers
    with ServiceHost(server, T, "scanner_adapter") as host:
        host.serve(Route(T.scanner_scan, (ScanRequest,), _scan))
        time.sleep(0.2)
        frame = _ask(client)
        assert frame.arrays["points"].tobytes() == CLOUD.tobytes()
        assert live_services(client, T) == ["scanner_adapter"]
    time.sleep(0.2)
    assert live_services(client, T) == []


def test_nobody_there_is_a_clear_error_not_a_hang(peers: Any) -> None:
    _, client, _ = peers
    t0 = time.perf_counter()
    with pytest.raises(ServiceUnavailable, match="cell/t1/scanner/scan"):
        _ask(client, timeout_s=5.0)
    assert time.perf_counter() - t0 < 1.0


def test_refusals_failures_and_bad_requests_keep_the_service_serving(peers: Any, caplog: Any) -> None:
    server, client, _ = peers
    with ServiceHost(server, T, "scanner_adapter") as host, caplog.at_level(logging.INFO):
        host.serve(Route(T.scanner_scan, (ScanRequest,), _scan))
        time.sleep(0.2)
        with pytest.raises(RemoteError, match="refused: pitch_scale 9") as refused:
            _ask(client, 9.0)
        assert refused.value.reply.request_id == "r"
        with pytest.raises(RemoteError, match="internal: ZeroDivisionError: boom"):
            _ask(client, 8.0)
        for bad in (b"not json", b'{"schema_id": "grindcell.scan-request/2", "request_id": "r"}'):
            replies = list(client.get(T.scanner_scan, payload=bad, timeout=2.0))
            assert replies[0].err is not None and b"bad-request" in replies[0].err.payload.to_bytes()
        assert "rejected a request: schema_id" in caplog.text
        assert _ask(client).message.request_id == "r"


def test_a_slow_reply_times_out(peers: Any) -> None:
    server, client, _ = peers
    with ServiceHost(server, T, "scanner_adapter") as host:
        host.serve(Route(T.scanner_scan, (ScanRequest,), _scan))
        time.sleep(0.2)
        with pytest.raises(RequestTimeout, match=r"within 0\.3 s"):
            _ask(client, 7.0, timeout_s=0.3)
