"""Gateway under load: 50 concurrent MES clients polling job status over HTTP (uvicorn process).

Starts the gateway as its own process on loopback (SQLite WAL in a temporary directory, no cell
on the bus, so the jobs stay queued and every poll is a database read plus authentication),
submits one job per client, then runs two rounds: *saturation* (every client polls its job as
fast as it can: the throughput, and the latency of a queue 50 deep) and *paced* (every client
polls every ``--interval`` s, far more often than the Retry-After of 2 s an MES is told: the
latency an MES sees). The clients run in this process and share the machine's cores with the
gateway. The goal is p95 < 100 ms.

    python bench/gateway.py [--clients 50] [--seconds 10] [--interval 0.25]
"""

from __future__ import annotations

import argparse
import socket
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from services.gateway.process import GatewayProcess

KEY = "gck_bench-admin-key-0123456789abcdef"
JOB = {"job_order": "WO-B", "equipment": "BENCH", "plan": 20}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _client(
    url: str, href: str, interval_s: float, stop: threading.Event, out: list[float], errors: list[int]
) -> None:
    with httpx.Client(base_url=url, headers={"X-API-Key": KEY}, timeout=10.0) as http:
        while not stop.is_set():
            t0 = time.perf_counter()
            r = http.get(href)
            out.append(time.perf_counter() - t0)
            if r.status_code != 200:
                errors.append(r.status_code)
            stop.wait(max(interval_s - (time.perf_counter() - t0), 0.0))


def _round(url: str, hrefs: list[str], seconds: float, interval_s: float, label: str) -> None:
    """Poll with every client for ``seconds``; print the figures."""
    stop = threading.Event()
    samples: list[list[float]] = [[] for _ in hrefs]
    errors: list[int] = []
    threads = [
        threading.Thread(target=_client, args=(url, h, interval_s, stop, s, errors), daemon=True)
        for h, s in zip(hrefs, samples, strict=True)
    ]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t0
    lat = np.array([x for s in samples for x in s]) * 1e3
    p50, p95, p99 = np.percentile(lat, [50, 95, 99])
    print(f"{label}: {len(hrefs)} clients, {elapsed:.1f} s, {len(lat)} requests ({len(errors)} not 200)")
    print(f"  throughput {len(lat) / elapsed:.0f} req/s")
    print(f"  latency ms p50 {p50:.1f}  p95 {p95:.1f}  p99 {p99:.1f}  max {lat.max():.1f}")
    print(f"  goal p95 < 100 ms: {'met' if p95 < 100 else 'NOT met'}")


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--interval", type=float, default=0.25, help="Poll interval of the paced round, s.")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        gw = GatewayProcess(
            "bench", _free_port(), Path(tmp) / "gw", [], KEY, {"GRINDCELL_LOG_LEVEL": "WARNING"}
        )
        gw.start()
        try:
            with httpx.Client(base_url=gw.url, headers={"X-API-Key": KEY}) as http:
                hrefs = [
                    http.post("/v1/calibration-jobs", json=JOB).json()["href"] for _ in range(args.clients)
                ]
            _round(gw.url, hrefs, args.seconds, 0.0, "saturation (no pause between polls)")
            _round(
                gw.url, hrefs, args.seconds, args.interval, f"paced (each client every {args.interval:g} s)"
            )
        finally:
            gw.stop()


if __name__ == "__main__":
    main()
