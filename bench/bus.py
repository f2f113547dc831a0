"""Point clouds over the bus: our codec + Zenoh beside raw Zenoh and pyzmq over TCP, one run.

A replier process holds 1M- and 2M-point clouds ((M, 3) float32, 12 and 24 MB); the requester
times request → reply → usable array, best of ``REPEATS``:

- ``codec+zenoh``: ``services.bus.request`` to a queryable answering a frame (XXH3-128 checksum
  computed by the sender and verified by the receiver, CongestionControl.BLOCK, shared memory
  pool sized from the largest cloud);
- ``codec+zenoh (no shm)``: the same with Zenoh's shared memory off;
- ``raw zenoh``: ``session.get`` of the same bytes (no header, no checksum);
- ``pyzmq tcp``: REQ/REP over tcp://127.0.0.1 of the same bytes.

Run: ``python bench/bus.py``.
"""

from __future__ import annotations

import multiprocessing as mp
import socket
import time
from datetime import UTC, datetime

import numpy as np
import zenoh
import zmq

from schemas.scan import ScanReply, ScanRequest
from services.bus import BusSettings, bus_session, encode, request

SIZES = (1_000_000, 2_000_000)
REPEATS = 7


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _clouds() -> dict[int, np.ndarray]:
    rng = np.random.default_rng(0)
    return {n: rng.normal(0.0, 100.0, (n, 3)).astype(np.float32) for n in SIZES}


def _zenoh_replier(endpoint: str, shm: bool, ready: mp.synchronize.Event) -> None:
    clouds = _clouds()
    settings = BusSettings(listen=(endpoint,), shared_memory=shm)
    with bus_session(settings) as s:
        ours = s.declare_queryable("bench/codec", zenoh.handlers.FifoChannel(4))
        raw = s.declare_queryable("bench/raw", zenoh.handlers.FifoChannel(4))
        raw_bytes = {n: c.tobytes() for n, c in clouds.items()}
        ready.set()
        while True:
            for q, codec in ((ours.handler.try_recv(), True), (raw.handler.try_recv(), False)):
                if q is None:
                    continue
                n = int(str(q.parameters.get("n")))
                if codec:
                    reply = ScanReply(request_id="b", source="bench", acquired=datetime.now(UTC))
                    q.reply(q.key_expr, encode(reply, {"points": clouds[n]}))
                else:
                    q.reply(q.key_expr, raw_bytes[n])
                q.drop()
            time.sleep(0.0002)


def _zmq_replier(port: int, ready: mp.synchronize.Event) -> None:
    data = {n: c.tobytes() for n, c in _clouds().items()}
    sock = zmq.Context().socket(zmq.REP)
    sock.bind(f"tcp://127.0.0.1:{port}")
    ready.set()
    while True:
        n = int(sock.recv())
        sock.send(data[n], copy=False)


def _best(fn: object, n: int) -> float:
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn(n)  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return min(times)


def _row(name: str, n: int, seconds: float) -> str:
    gbps = n * 12 / seconds / 1e9
    return f"{name:<24} {n:>9,d} {n * 12 / 1e6:>7.0f} MB {seconds * 1e3:>8.1f} ms {gbps:>6.2f} GB/s"


def main() -> None:
    ctx = mp.get_context("spawn")
    print(f"{'path':<24} {'points':>9} {'size':>10} {'time':>11} {'rate':>11}")
    expected = _clouds()
    for shm in (True, False):
        endpoint = f"tcp/127.0.0.1:{_port()}"
        ready = ctx.Event()
        proc = ctx.Process(target=_zenoh_replier, args=(endpoint, shm, ready), daemon=True)
        proc.start()
        ready.wait(30)
        with bus_session(BusSettings(connect=(endpoint,), shared_memory=shm)) as s:
            time.sleep(0.5)

            def ours(n: int, s: zenoh.Session = s) -> np.ndarray:
                msg = ScanRequest(request_id="b")
                frame = request(s, f"bench/codec?n={n}", msg, (ScanReply,), 30.0)
                return np.asarray(frame.arrays["points"])

            def raw(n: int, s: zenoh.Session = s) -> np.ndarray:
                reply = next(iter(s.get(f"bench/raw?n={n}", timeout=30.0,
                                        congestion_control=zenoh.CongestionControl.BLOCK)))
                assert reply.ok is not None, reply.err
                return np.frombuffer(reply.ok.payload.to_bytes(), np.float32).reshape(-1, 3)

            for n in SIZES:
                assert np.array_equal(ours(n), expected[n]) and np.array_equal(raw(n), expected[n])
                label = "" if shm else " (no shm)"
                print(_row("codec+zenoh" + label, n, _best(ours, n)))
                print(_row("raw zenoh" + label, n, _best(raw, n)))
        proc.terminate()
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
        print(_row("pyzmq tcp", n, _best(zmq_get, n)))
    proc.terminate()


if __name__ == "__main__":
    main()
