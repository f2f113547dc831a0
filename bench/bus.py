"""Point clouds over the bus: our codec + Zenoh beside raw Zenoh and pyzmq over TCP, one run.

A replier process holds 1M- and 2M-point clouds ((M, 3) float32, 12 and 24 MB); the requester
times request → reply → usable array (best and median of ``REPEATS``; the goal, ≥ ``GOAL_GBPS``
GB/s effective, is the same-host figure, shared memory on; over TCP alone raw Zenoh stays below it):

- ``codec+zenoh``: ``services.bus.request`` to a queryable served as every service serves one
  (``services.bus.rpc.serve``): a frame with the XXH3-128 checksum computed by the sender and
  verified by the receiver, CongestionControl.BLOCK, written into the session's shared-memory
  pool (sized from the largest cloud);
- ``codec+zenoh (no shm)``: the same with Zenoh's shared memory off;
- ``raw zenoh``: ``session.get`` of the same bytes (no header, no checksum);
- ``pyzmq tcp``: REQ/REP over tcp://127.0.0.1 of the same bytes.

``--breakdown`` then times each step of one request on both sides, shared memory on (median of
``REPEATS``, ms, and minor page faults), for the frame built as new ``bytes`` per message
(``encode``: how the bus sent it before) and as ``services.bus.shm.frame_payload`` sends it now
(``encode_into`` the thread's reused scratch buffer, then a copy into the session's pool). With
shared memory off the bus still sends ``encode``'s bytes.

Run: ``python bench/bus.py [--breakdown]``.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing as mp
import resource
import socket
import statistics
import threading
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

import numpy as np
import zenoh
import zmq

from schemas.scan import ScanReply, ScanRequest
from services.bus import BusSettings, Frame, bus_session, decode, encode, request
from services.bus.codec import Scratch, encode_into
from services.bus.rpc import Reply, Route, drain, serve
from services.bus.shm import pool_of

SIZES = (1_000_000, 2_000_000)
REPEATS = 9
GOAL_GBPS = 1.4
BLOCK = zenoh.CongestionControl.BLOCK


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _clouds() -> dict[int, np.ndarray]:
    rng = np.random.default_rng(0)
    return {n: rng.normal(0.0, 100.0, (n, 3)).astype(np.float32) for n in SIZES}


def _scan_reply() -> ScanReply:
    return ScanReply(request_id="b", source="bench", acquired=datetime.now(UTC))


def _faults() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def _zenoh_replier(endpoint: str, shm: bool, ready: Any, stats: Any) -> None:
    """Serve ``bench/codec/<n>`` (the services' path), ``bench/raw/<n>`` and, for the breakdown,
    ``bench/steps/{bytes,bus}/<n>`` (the same steps, timed, reported on ``stats``)."""
    clouds = _clouds()
    raw_bytes = {n: c.tobytes() for n, c in clouds.items()}
    with bus_session(BusSettings(listen=(endpoint,), shared_memory=shm)) as s:
        pool = pool_of(s)
        keep: list[Any] = []
        for n in SIZES:

            def scan(frame: Frame[Any], n: int = n) -> Reply:
                return _scan_reply(), {"points": clouds[n]}

            keep.append(serve(s, Route(f"bench/codec/{n}", (ScanRequest,), scan)))

            def answer_raw(q: zenoh.Query, n: int = n) -> None:
                q.reply(q.key_expr, raw_bytes[n])
                q.drop()

            raw = s.declare_queryable(f"bench/raw/{n}", zenoh.handlers.FifoChannel(4))
            keep.append((raw, drain(raw.handler, answer_raw, f"raw-{n}")))
            for how in ("bytes", "bus"):
                scratch = Scratch()  # one per worker thread, as services.bus.shm keeps

                def timed(q: zenoh.Query, n: int = n, how: str = how, scratch: Scratch = scratch) -> None:
                    f0, t0 = _faults(), time.perf_counter()
                    decode(q.payload.to_bytes() if q.payload is not None else b"", (ScanRequest,))
                    message, arrays = _scan_reply(), {"points": clouds[n]}
                    f1, t1 = _faults(), time.perf_counter()
                    frame = (
                        encode(message, arrays) if how == "bytes" else encode_into(message, arrays, scratch)
                    )
                    f2, t2 = _faults(), time.perf_counter()
                    payload = (pool.payload(frame) if pool is not None and how == "bus" else None) or frame
                    f3, t3 = _faults(), time.perf_counter()
                    q.reply(q.key_expr, payload)
                    f4, t4 = _faults(), time.perf_counter()
                    q.drop()
                    del payload, frame
                    f5, t5 = _faults(), time.perf_counter()
                    marks = [(t0, f0), (t1, f1), (t2, f2), (t3, f3), (t4, f4), (t5, f5)]
                    stats.put([(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(marks)])

                q = s.declare_queryable(f"bench/steps/{how}/{n}", zenoh.handlers.FifoChannel(4))
                keep.append((q, drain(q.handler, timed, f"steps-{how}-{n}")))
        ready.set()
        threading.Event().wait()


def _zmq_replier(port: int, ready: Any) -> None:
    data = {n: c.tobytes() for n, c in _clouds().items()}
    sock = zmq.Context().socket(zmq.REP)
    sock.bind(f"tcp://127.0.0.1:{port}")
    ready.set()
    while True:
        n = int(sock.recv())
        sock.send(data[n], copy=False)


def _times(fn: Callable[[int], object], n: int) -> list[float]:
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn(n)
        times.append(time.perf_counter() - t0)
    return times


def _row(name: str, n: int, times: list[float]) -> str:
    best, median = min(times), statistics.median(times)
    gbps = n * 12 / best / 1e9
    mark = "" if name != "codec+zenoh" else ("  ≥ goal" if gbps >= GOAL_GBPS else "  < goal")
    return (
        f"{name:<24} {n:>9,d} {n * 12 / 1e6:>5.0f} MB {best * 1e3:>7.1f} ms {median * 1e3:>7.1f} ms"
        f" {gbps:>6.2f} GB/s {n * 12 / median / 1e9:>6.2f} GB/s{mark}"
    )


STEPS_SENDER = ("decode + handler", "encode", "copy into shm pool", "query.reply", "drop + free")
STEPS_RECEIVER = ("request → first reply", "payload.to_bytes", "decode (checksum)")


def _breakdown(s: zenoh.Session, stats: Any, expected: dict[int, np.ndarray]) -> None:
    print(f"\nbreakdown, shared memory on: median of {REPEATS}, ms (minor page faults)")
    for n in SIZES:
        for how in ("bytes", "bus"):
            sender: list[list[tuple[float, int]]] = []
            receiver: list[list[tuple[float, int]]] = []
            for i in range(REPEATS + 1):
                f0, t0 = _faults(), time.perf_counter()
                replies = s.get(
                    f"bench/steps/{how}/{n}",
                    payload=encode(ScanRequest(request_id="b")),
                    timeout=30.0,
                    congestion_control=BLOCK,
                )
                reply = next(iter(replies))
                f1, t1 = _faults(), time.perf_counter()
                assert reply.ok is not None
                data = reply.ok.payload.to_bytes()
                f2, t2 = _faults(), time.perf_counter()
                frame = decode(data, (ScanReply,))
                f3, t3 = _faults(), time.perf_counter()
                assert np.array_equal(frame.arrays["points"], expected[n])
                del frame, data, reply, replies
                got = stats.get(timeout=30)
                if i:  # the first is a warm-up
                    sender.append(got)
                    receiver.append([(t1 - t0, f1 - f0), (t2 - t1, f2 - f1), (t3 - t2, f3 - f2)])
            label = (
                "encode → new bytes (before)" if how == "bytes" else "encode_into scratch → shm pool (now)"
            )
            total = statistics.median(r[0][0] + r[1][0] + r[2][0] for r in receiver)
            print(f"  {n:,d} points, {label}: total {total * 1e3:.1f} ms, {n * 12 / total / 1e9:.2f} GB/s")
            for side, names, rows in (
                ("sender", STEPS_SENDER, sender),
                ("receiver", STEPS_RECEIVER, receiver),
            ):
                cells = []
                for k, name in enumerate(names):
                    ms = statistics.median(r[k][0] for r in rows) * 1e3
                    faults = int(statistics.median(r[k][1] for r in rows))
                    cells.append(f"{name} {ms:.1f} ({faults})")
                print(f"    {side:<8} " + " · ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--breakdown", action="store_true", help="also time each step of a request")
    args = parser.parse_args()
    ctx = mp.get_context("spawn")
    print(
        f"{'path':<24} {'points':>9} {'size':>8} {'best':>10} {'median':>10} {'rate best':>11} {'median':>11}"
    )
    expected = _clouds()
    for shm in (True, False):
        endpoint = f"tcp/127.0.0.1:{_port()}"
        ready, stats = ctx.Event(), ctx.Queue()
        proc = ctx.Process(target=_zenoh_replier, args=(endpoint, shm, ready, stats), daemon=True)
        proc.start()
        if not ready.wait(60):
            raise SystemExit("the replier did not start")
        with bus_session(BusSettings(connect=(endpoint,), shared_memory=shm)) as s:
            time.sleep(0.5)

            def ours(n: int, s: zenoh.Session = s) -> np.ndarray:
                frame = request(s, f"bench/codec/{n}", ScanRequest(request_id="b"), (ScanReply,), 30.0)
                return np.asarray(frame.arrays["points"])

            def raw(n: int, s: zenoh.Session = s) -> np.ndarray:
                reply = next(iter(s.get(f"bench/raw/{n}", timeout=30.0, congestion_control=BLOCK)))
                assert reply.ok is not None, reply.err
                return np.frombuffer(reply.ok.payload.to_bytes(), np.float32).reshape(-1, 3)

            label = "" if shm else " (no shm)"
            for n in SIZES:
                assert np.array_equal(ours(n), expected[n]) and np.array_equal(raw(n), expected[n])
                print(_row("codec+zenoh" + label, n, _times(ours, n)))
                print(_row("raw zenoh" + label, n, _times(raw, n)))
            if args.breakdown and shm:  # with shared memory off the bus sends ``encode``'s bytes
                _breakdown(s, stats, expected)
                print()
        proc.terminate()
        proc.join(5)
    port = _port()
    ready = ctx.Event()
    proc = ctx.Process(target=_zmq_replier, args=(port, ready), daemon=True)
    proc.start()
    ready.wait(30)
    sock = zmq.Context().socket(zmq.REQ)
    sock.connect(f"tcp://127.0.0.1:{port}")

    def zmq_get(n: int) -> np.ndarray:
        sock.send(str(n).encode())
        return np.frombuffer(sock.recv(copy=False).buffer, np.float32).reshape(-1, 3)

    for n in SIZES:
        assert np.array_equal(zmq_get(n), expected[n])
        print(_row("pyzmq tcp", n, _times(zmq_get, n)))
    sock.close(0)
    proc.terminate()
    proc.join(5)


if __name__ == "__main__":
    main()
