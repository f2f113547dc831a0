"""Gateway under load: 50 concurrent MES clients polling job status over HTTP (uvicorn process).

Starts the gateway as its own process on loopback (SQLite WAL in a temporary directory, no cell
on the bus, so the jobs stay queued and every poll is a database read plus authentication),
submits one job per client, then runs two rounds: *saturation* (every client polls its job as
fast as it can: the throughput, and the latency of a queue 50 deep) and *paced* (every client
polls every ``--interval`` s, far more often than the Retry-After of 2 s an MES is told: the
latency an MES sees). The clients run in this process and share the machine's cores with the
gateway. The goal is p95 < 100 ms. Each round also prints the CPU time per request of the server
and of the clients, and the saturation round the least mean latency those allow: with 50
requests always in flight the mean latency is 50 / throughput (Little's law), and throughput is at
most 1 / (server CPU per request) — one Python process, one GIL — and at most cores / (server +
clients CPU per request).

On 2 cores: before the polled path was trimmed (a sync auth dependency, a sync endpoint and the
response-model check each in the thread pool, an ORM read; thread hops that made the event loop
wait for the GIL on every socket send), the server spent 1.54 ms CPU per poll: 493 req/s,
saturation p50 79 ms, p95 198 ms (floor 77 ms mean), paced p95 111 ms. After (auth from the
in-memory key cache on the event loop, one Core read on the event loop's own SQLite connection,
the dict sent as JSON), 0.74–0.78 ms: 864–1149 req/s, saturation p50 38–48 ms, p95 51–75 ms
(floor 37–39 ms), paced p95 32–46 ms (three runs).

``--mixed`` adds the run of issue 16: ``--submitters`` (200) clients each POSTing calibration jobs
back to back (a fresh Idempotency-Key each) beside the pollers, for ``--mixed-seconds`` (60): POST
and GET latency percentiles, errors, jobs lost (answered 202 but not found afterwards), the
server's CPU per request and the Little's-law floor of the mean latency with every client's
request always in flight. Goals: POST p95 ≤ 250 ms, GET p95 ≤ 100 ms.

    python bench/gateway.py [--clients 50] [--seconds 10] [--interval 0.25] [--mixed]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from services.cell.gateway_process import GatewayProcess
from services.cell.ports import free_port

KEY = "gck_bench-admin-key-0123456789abcdef"
JOB = {"job_order": "WO-B", "equipment": "BENCH", "plan": 20}


def _cpu_s(pid: int) -> float:
    """User + system CPU time of process ``pid`` so far, s (Linux ``/proc``)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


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


def _round(
    url: str, hrefs: list[str], seconds: float, interval_s: float, label: str, server_pid: int
) -> None:
    """Poll with every client for ``seconds``; print the figures."""
    stop = threading.Event()
    samples: list[list[float]] = [[] for _ in hrefs]
    errors: list[int] = []
    threads = [
        threading.Thread(target=_client, args=(url, h, interval_s, stop, s, errors), daemon=True)
        for h, s in zip(hrefs, samples, strict=True)
    ]
    t0, server0, clients0 = time.perf_counter(), _cpu_s(server_pid), time.process_time()
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t0
    server_ms = (_cpu_s(server_pid) - server0) * 1e3
    clients_ms = (time.process_time() - clients0) * 1e3
    lat = np.array([x for s in samples for x in s]) * 1e3
    n = len(lat)
    p50, p95, p99 = np.percentile(lat, [50, 95, 99])
    print(f"{label}: {len(hrefs)} clients, {elapsed:.1f} s, {n} requests ({len(errors)} not 200)")
    print(f"  throughput {n / elapsed:.0f} req/s")
    print(f"  latency ms p50 {p50:.1f}  p95 {p95:.1f}  p99 {p99:.1f}  max {lat.max():.1f}")
    print(f"  CPU per request: server {server_ms / n:.2f} ms, clients {clients_ms / n:.2f} ms")
    print(f"  goal p95 < 100 ms: {'met' if p95 < 100 else 'NOT met'}")
    if interval_s == 0.0:
        _saturation_floor(len(hrefs), server_ms / n, clients_ms / n)


def _saturation_floor(clients: int, server_ms: float, clients_ms: float) -> None:
    """Print the least mean latency a closed loop of ``clients`` can have on this machine.

    Every client always has one request in flight, so by Little's law the mean latency is
    ``clients / throughput``. The server is one Python process (one GIL: at most one core of
    Python), so throughput ≤ 1 / server CPU per request; server and clients share the cores, so
    throughput ≤ cores / (server + clients CPU per request).
    """
    cores = os.cpu_count() or 1
    max_rate = min(1e3 / server_ms, cores * 1e3 / (server_ms + clients_ms))
    floor_ms = clients * 1e3 / max_rate
    print(
        f"  floor: {clients} requests always in flight, at most {max_rate:.0f} req/s "
        f"(1 / {server_ms:.2f} ms server CPU, or {cores} cores / {server_ms + clients_ms:.2f} ms server + "
        f"clients CPU) → mean latency ≥ {floor_ms:.0f} ms; p95 < 100 ms "
        f"{'is reachable' if floor_ms < 70 else 'cannot be met on this machine in this round'}"
    )


def _submitter(
    url: str, stop: threading.Event, out: list[float], ids: list[str], errors: list[int], think_s: float
) -> None:
    with httpx.Client(base_url=url, headers={"X-API-Key": KEY}, timeout=60.0) as http:
        while not stop.is_set():
            t0 = time.perf_counter()
            try:
                r = http.post(
                    "/v1/calibration-jobs", json=JOB, headers={"Idempotency-Key": os.urandom(16).hex()}
                )
            except httpx.HTTPError:
                errors.append(-1)
                continue
            out.append(time.perf_counter() - t0)
            if r.status_code == 202:
                ids.append(r.json()["id"])
            else:
                errors.append(r.status_code)
            stop.wait(think_s)


def _percentiles(label: str, seconds: list[float]) -> str:
    if not seconds:
        return f"{label}: no requests"
    ms = np.array(seconds) * 1e3
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return f"{label}: {len(ms)} requests, p50 {p50:.0f}  p95 {p95:.0f}  p99 {p99:.0f}  max {ms.max():.0f} ms"


def _mixed(url: str, hrefs: list[str], submitters: int, seconds: float, think_s: float, pid: int) -> None:
    """``submitters`` POSTing back to back (after ``think_s``) beside ``len(hrefs)`` pollers."""
    stop = threading.Event()
    posts: list[list[float]] = [[] for _ in range(submitters)]
    gets: list[list[float]] = [[] for _ in hrefs]
    ids: list[str] = []
    errors: list[int] = []
    threads = [
        threading.Thread(target=_submitter, args=(url, stop, p, ids, errors, think_s), daemon=True)
        for p in posts
    ] + [
        threading.Thread(target=_client, args=(url, h, 0.25, stop, g, errors), daemon=True)
        for h, g in zip(hrefs, gets, strict=True)
    ]
    t0, server0, clients0 = time.perf_counter(), _cpu_s(pid), time.process_time()
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join()
    elapsed = time.perf_counter() - t0
    server_ms = (_cpu_s(pid) - server0) * 1e3
    clients_ms = (time.process_time() - clients0) * 1e3
    post_s = [x for p in posts for x in p]
    get_s = [x for g in gets for x in g]
    n = len(post_s) + len(get_s)
    with httpx.Client(base_url=url, headers={"X-API-Key": KEY}, timeout=60.0) as http:
        lost = sum(http.get(f"/v1/calibration-jobs/{i}").status_code != 200 for i in ids)
    print(
        f"mixed: {submitters} submitters (think {think_s:g} s) + {len(hrefs)} pollers (every 0.25 s), "
        f"{elapsed:.0f} s, {n} requests, {len(errors)} errors, {lost} of {len(ids)} accepted jobs lost"
    )
    print("  " + _percentiles("POST", post_s) + f"   (goal p95 ≤ 250 ms: {_met(post_s, 250)})")
    print("  " + _percentiles("GET ", get_s) + f"   (goal p95 ≤ 100 ms: {_met(get_s, 100)})")
    print(f"  throughput {len(post_s) / elapsed:.0f} POST/s + {len(get_s) / elapsed:.0f} GET/s")
    print(f"  CPU per request: server {server_ms / n:.2f} ms, clients {clients_ms / n:.2f} ms")
    cores = os.cpu_count() or 1
    max_rate = min(1e3 / (server_ms / n), cores * 1e3 / ((server_ms + clients_ms) / n))
    if think_s == 0:  # Little's law: every submitter always has a POST in flight
        print(
            f"  floor: {submitters} POSTs always in flight, at most {max_rate:.0f} req/s on this machine "
            f"→ mean POST latency ≥ {submitters * 1e3 / max_rate:.0f} ms"
        )


def _met(seconds: list[float], goal_ms: float) -> str:
    return "met" if seconds and np.percentile(np.array(seconds) * 1e3, 95) <= goal_ms else "NOT met"


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--interval", type=float, default=0.25, help="Poll interval of the paced round, s.")
    parser.add_argument("--mixed", action="store_true", help="Also the 200 submitters + pollers run.")
    parser.add_argument("--mixed-only", action="store_true", help="Only the mixed run.")
    parser.add_argument("--submitters", type=int, default=200)
    parser.add_argument("--mixed-seconds", type=float, default=60.0)
    parser.add_argument("--think", type=float, default=0.0, help="Pause of a submitter between POSTs, s.")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        gw = GatewayProcess(
            "bench", free_port(), Path(tmp) / "gw", [], KEY, {"GRINDCELL_LOG_LEVEL": "WARNING"}
        )
        gw.start()
        assert gw.process is not None
        pid = gw.process.pid
        try:
            with httpx.Client(base_url=gw.url, headers={"X-API-Key": KEY}) as http:
                hrefs = [
                    http.post("/v1/calibration-jobs", json=JOB).json()["href"] for _ in range(args.clients)
                ]
            if not args.mixed_only:
                _round(gw.url, hrefs, args.seconds, 0.0, "saturation (no pause between polls)", pid)
                paced = f"paced (each client every {args.interval:g} s)"
                _round(gw.url, hrefs, args.seconds, args.interval, paced, pid)
            if args.mixed or args.mixed_only:
                _mixed(gw.url, hrefs, args.submitters, args.mixed_seconds, args.think, pid)
        finally:
            gw.stop()


if __name__ == "__main__":
    main()
