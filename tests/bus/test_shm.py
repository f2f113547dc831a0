"""Frames through the shared-memory pool, and without it: same bytes, same arrays, same checksums."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from datetime import UTC, datetime
from typing import Any

import numpy as np
import pytest
import xxhash
import zenoh

from schemas.bus import ErrorReply
from schemas.scan import ScanReply, ScanRequest
from services.bus import BusSettings, CodecError, Frame, Route, bus_session, decode, encode, request
from services.bus.rpc import serve
from services.bus.shm import SHM_MIN_BYTES, ShmPool, frame_payload, pool_of
from services.cell.ports import free_port

KEY = "t1/echo"
WHEN = datetime(2024, 5, 6, 7, 8, 9, tzinfo=UTC)
CLOUD = np.random.default_rng(7).normal(0.0, 100.0, (200_000, 3)).astype(np.float32)  # 2.4 MB
INDEX = np.arange(200_000, dtype=np.int64)
ARRAYS: dict[str, np.ndarray] = {"points": CLOUD, "pose_index": INDEX}


def _echo(frame: Frame[Any]) -> tuple[ScanReply, dict[str, np.ndarray]]:
    """Reply with the request's arrays, or the cloud if it had none."""
    reply = ScanReply(request_id=frame.message.request_id, source="echo", acquired=WHEN)
    return reply, dict(frame.arrays) or ARRAYS


def _reply() -> ScanReply:
    return ScanReply(request_id="r", source="echo", acquired=WHEN)


@contextmanager
def _pair(server_shm: bool, client_shm: bool, **client: Any) -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with ExitStack() as stack:
        a = stack.enter_context(
            bus_session(
                BusSettings(cell_id="t1", listen=(endpoint,), shared_memory=server_shm, lease_ms=1000)
            )
        )
        b = stack.enter_context(
            bus_session(
                BusSettings(
                    cell_id="t1", connect=(endpoint,), shared_memory=client_shm, lease_ms=1000, **client
                )
            )
        )
        queryable, _ = serve(a, Route(KEY, (ScanRequest,), _echo))
        time.sleep(0.3)
        yield a, b
        queryable.undeclare()


@pytest.fixture(params=[(True, True), (True, False), (False, True), (False, False)], ids=str)
def pair(request: Any) -> Iterator[tuple[zenoh.Session, zenoh.Session, bool]]:
    """Server and client sessions, and whether frames between them can travel in shared memory."""
    with _pair(*request.param) as (server, client):
        yield server, client, all(request.param)


def _digests(arrays: dict[str, np.ndarray]) -> dict[str, str]:
    return {name: xxhash.xxh3_128_hexdigest(np.ascontiguousarray(a).data) for name, a in arrays.items()}


def test_sessions_get_a_pool_only_with_shared_memory_on() -> None:
    with (
        bus_session(BusSettings(shared_memory=True)) as on,
        bus_session(BusSettings(shared_memory=False)) as off,
    ):
        pool = pool_of(on)
        assert pool is not None and pool.size_bytes == BusSettings().shm_pool_bytes
        assert pool_of(off) is None
    assert pool_of(on) is None  # detached with the session


def test_a_pool_payload_holds_the_frame_bytes() -> None:
    pool = ShmPool(8 << 20)
    frame = encode(_reply(), ARRAYS)
    shared = frame_payload(_reply(), ARRAYS, pool)
    assert isinstance(shared, zenoh.ZBytes) and shared.as_shm() is not None
    assert shared.to_bytes() == frame
    assert frame_payload(_reply(), ARRAYS, None) == frame  # no pool: encode's bytes
    small = {"T": np.eye(4)}
    assert len(encode(_reply(), small)) < SHM_MIN_BYTES
    assert frame_payload(_reply(), small, pool) == encode(_reply(), small)  # not worth a buffer
    assert frame_payload(_reply(), None, pool) == encode(_reply())  # JSON stays bytes


def test_replies_and_requests_are_identical_with_shared_memory_on_or_off(pair: Any) -> None:
    _, client, shared = pair
    raw = next(iter(client.get(KEY, payload=encode(ScanRequest(request_id="z")), timeout=5.0)))
    assert raw.ok is not None and (raw.ok.payload.as_shm() is not None) == shared
    assert raw.ok.payload.to_bytes() == encode(_reply().model_copy(update={"request_id": "z"}), ARRAYS)
    got = request(client, KEY, ScanRequest(request_id="a"), (ScanReply,), 5.0)
    assert {k: a.tobytes() for k, a in got.arrays.items()} == {k: a.tobytes() for k, a in ARRAYS.items()}
    assert _digests(dict(got.arrays)) == _digests(ARRAYS)
    sent = {"points": CLOUD[::-1].copy()}
    echoed = request(client, KEY, ScanRequest(request_id="b"), (ScanReply,), 5.0, arrays=sent)
    np.testing.assert_array_equal(echoed.arrays["points"], sent["points"])
    assert _digests(dict(echoed.arrays)) == _digests(sent)


def test_the_scratch_frame_is_copied_when_sent(pair: Any) -> None:
    """A request's frame lives in the thread's reused buffer: the next one must not change what went."""
    _, client, _ = pair
    for k in range(3):
        sent = {"points": CLOUD + k}
        echoed = request(client, KEY, ScanRequest(request_id=f"s{k}"), (ScanReply,), 5.0, arrays=sent)
        assert echoed.arrays["points"].tobytes() == sent["points"].tobytes()


def test_a_pool_too_small_for_the_frame_falls_back(caplog: Any) -> None:
    small = BusSettings(max_cloud_points=10_000)  # a 1 MiB pool, and a 4 MB frame
    assert small.shm_pool_bytes < len(encode(_reply(), ARRAYS))
    with (
        _pair(True, True, max_cloud_points=10_000) as (_, client),
        caplog.at_level(logging.WARNING, logger="services.bus.shm"),
    ):
        for k in range(2):
            sent = {"points": CLOUD * (k + 1)}
            echoed = request(client, KEY, ScanRequest(request_id="r"), (ScanReply,), 5.0, arrays=sent)
            assert echoed.arrays["points"].tobytes() == sent["points"].tobytes()
    assert caplog.text.count("exceeds the 1048576-byte shared-memory pool") == 1  # said once


def test_a_full_pool_falls_back_and_recovers_when_buffers_are_dropped() -> None:
    frame = encode(_reply(), ARRAYS)
    pool = ShmPool(2 * len(frame) + (1 << 20))
    held = [pool.payload(frame), pool.payload(frame)]
    assert all(isinstance(h, zenoh.ZBytes) for h in held)
    assert pool.payload(frame) is None  # both buffers still referenced
    fallback = frame_payload(_reply(), ARRAYS, pool)
    assert isinstance(fallback, bytearray) and fallback == frame  # the scratch frame instead
    del held
    again = pool.payload(frame)  # collected, reused
    assert again is not None and again.to_bytes() == frame


def test_a_corrupt_frame_in_shared_memory_is_rejected_with_a_logged_reason(caplog: Any) -> None:
    with _pair(True, True) as (server, client):
        corrupt = bytearray(encode(ScanRequest(request_id="c"), {"points": CLOUD}))
        corrupt[-7] ^= 0x10
        client_pool = pool_of(client)
        assert client_pool is not None
        shared = client_pool.payload(corrupt)
        assert shared is not None
        with caplog.at_level(logging.WARNING):
            replies = list(client.get(KEY, payload=shared, timeout=5.0))
        assert replies[0].err is not None
        error = decode(replies[0].err.payload.to_bytes(), (ErrorReply,)).message
        assert error.code == "bad-request" and "checksum mismatch" in error.message
        assert "rejected a request: arrays['points']: xxh3-128 checksum mismatch" in caplog.text
        # the service keeps serving, and a corrupt reply is refused by the requester
        served = request(client, KEY, ScanRequest(request_id="d"), (ScanReply,), 5.0)
        assert served.arrays["points"].tobytes() == CLOUD.tobytes()
        bad_reply = bytearray(encode(_reply(), {"points": CLOUD}))
        bad_reply[100_000] ^= 0x01
        pool = pool_of(server)
        assert pool is not None

        def lie(q: zenoh.Query, pool: ShmPool = pool) -> None:
            q.reply(q.key_expr, pool.payload(bad_reply))
            q.drop()

        liar = server.declare_queryable("t1/liar", lie)
        time.sleep(0.2)
        with pytest.raises(CodecError, match="checksum mismatch"):
            request(client, "t1/liar", ScanRequest(request_id="e"), (ScanReply,), 5.0)
        liar.undeclare()
