"""Stalls, idempotency and a short load run on the running gateway, and its transport: ``/healthz``
answers within 50 ms while the largest allowed upload is parsed (a 9 MiB path CSV held it 9.9 s),
concurrent submissions lose nothing and replays return the first job, and off loopback the
gateway speaks HTTPS only."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from conftest import AttackTally
from http_served import ROOT, UPLOAD_LIMIT, Served, request, send_json, serve
from pydantic import ValidationError

from services.cell.ports import free_port
from services.gateway.settings import GatewaySettings
from services.io.blade_files import PATH_COLUMNS

# The attack suite runs alone: /healthz within 50 ms while an upload is parsed.
pytestmark = pytest.mark.serial

#: The longest /healthz answer allowed while an upload is parsed, ms.
STALL_MS = 50.0
JOB = {"job_order": "WO-LOAD", "equipment": "CELL-03", "plan": 13}


def _largest_path_csv() -> bytes:
    """A valid path CSV just under the child's upload limit."""
    header = ",".join(PATH_COLUMNS) + "\n"
    row = "{x:.6f},0.000000,0.000000,0,0,1,1,0,0,20,{k},1\n"
    lines, size, k = [header], len(header), 0
    while True:
        line = row.format(x=k * 0.01, k=k // 1000)
        if size + len(line) > UPLOAD_LIMIT:
            return "".join(lines).encode()
        lines.append(line)
        size += len(line)
        k += 1


def test_healthz_answers_within_50_ms_while_the_largest_upload_is_parsed(
    gateway: Served, attack_tally: AttackTally
) -> None:
    body = _largest_path_csv()
    assert UPLOAD_LIMIT - 100 < len(body) <= UPLOAD_LIMIT
    outcome: dict[str, object] = {}

    def upload() -> None:
        started = time.perf_counter()
        outcome["status"] = request(
            gateway.connection(120.0),
            "POST",
            "/v1/paths?name=largest",
            body,
            gateway.headers(**{"Content-Type": "text/csv"}),
        )[0]
        outcome["s"] = time.perf_counter() - started

    probe = gateway.connection()
    request(probe, "GET", "/healthz")  # connected and warm
    small = body[: body.index(b"\n", 2000) + 1]  # the worker processes up (the lifespan starts them)
    status = request(
        probe, "POST", "/v1/paths?name=small", small, gateway.headers(**{"Content-Type": "text/csv"})
    )[0]
    assert status == 201
    thread = threading.Thread(target=upload)
    thread.start()
    latencies = []
    while thread.is_alive():
        started = time.perf_counter()
        assert request(probe, "GET", "/healthz")[0] == 200
        latencies.append((time.perf_counter() - started) * 1000)
        time.sleep(0.01)
    thread.join()
    assert outcome["status"] == 201, outcome
    worst = max(latencies)
    attack_tally.stall(worst)
    attack_tally.tried(len(latencies) + 1)
    # The parse took long enough to be measured against (hundreds of probes on this machine).
    assert len(latencies) >= 10 and float(outcome["s"]) > 0.2, (len(latencies), outcome)  # type: ignore[arg-type]
    slow = [f"{ms:.0f} ms at probe {i}" for i, ms in enumerate(latencies) if ms > STALL_MS]
    assert worst <= STALL_MS, f"/healthz took {worst:.1f} ms during a {outcome['s']:.1f} s parse: {slow}"


def test_a_short_load_run_loses_no_job_and_replays_are_the_first_answer(
    gateway: Served, attack_tally: AttackTally
) -> None:
    n = 120

    def submit(i: int) -> tuple[int, str]:
        conn = gateway.connection()
        headers = gateway.headers(**{"Idempotency-Key": f"load-{i}"})
        status, doc = send_json(conn, "POST", "/v1/calibration-jobs", {**JOB, "seed": i}, headers)
        return status, doc.get("id", "")

    started = time.perf_counter()
    with ThreadPoolExecutor(16) as pool:
        first = list(pool.map(submit, range(n)))
        again = list(pool.map(submit, range(n)))
    elapsed = time.perf_counter() - started
    assert {s for s, _ in first} == {202} and {s for s, _ in again} == {202}
    assert [i for _, i in again] == [i for _, i in first], "a replay returns the first job"
    ids = {i for _, i in first}
    assert len(ids) == n
    # Every accepted job is stored: found one by one and in the listing.
    conn = gateway.connection()
    lost = [
        i
        for i in ids
        if request(conn, "GET", f"/v1/calibration-jobs/{i}", headers=gateway.headers("read"))[0] != 200
    ]
    listed, cursor = set(), None
    while True:
        path = "/v1/calibration-jobs?limit=100" + (f"&cursor={cursor}" if cursor else "")
        _, _, data = request(conn, "GET", path, headers=gateway.headers("read"))
        page = json.loads(data)
        listed |= {j["id"] for j in page["items"] if j["job_order"] == "WO-LOAD"}
        cursor = page["next_cursor"]
        if cursor is None:
            break
    lost += sorted(ids - listed)
    attack_tally.tried(2 * n, server_errors=sum(s >= 500 for s, _ in first + again))
    attack_tally.lost(len(lost))
    assert not lost and listed == ids
    # The same key with another body is refused, not a second job.
    status, doc = send_json(
        conn,
        "POST",
        "/v1/calibration-jobs",
        {**JOB, "seed": 999},
        gateway.headers(**{"Idempotency-Key": "load-0"}),
    )
    assert status == 422 and "Idempotency-Key" in doc["detail"]
    print(f"load: {2 * n} submissions in {elapsed:.2f} s")


def _certificate(tmp: Path) -> tuple[Path, Path]:
    cert, key = tmp / "gw.crt", tmp / "gw.key"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
         "-days", "2", "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1",
         "-keyout", str(key), "-out", str(cert)],
        check=True, capture_output=True,
    )  # fmt: skip
    return cert, key


def test_off_loopback_plain_http_is_refused_at_start(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match=r"gateway_host: 0\.0\.0\.0 is not loopback"):
        GatewaySettings(gateway_host="0.0.0.0", gateway_data_dir=tmp_path)
    cert, key = _certificate(tmp_path)
    served = GatewaySettings(
        gateway_host="0.0.0.0",
        gateway_tls_certificate=cert,
        gateway_tls_private_key=key,
        gateway_data_dir=tmp_path,
    )
    assert served.tls
    with pytest.raises(ValidationError, match="give both or neither"):
        GatewaySettings(gateway_tls_certificate=cert, gateway_data_dir=tmp_path)
    assert not GatewaySettings(gateway_host="0.0.0.0", gateway_allow_plain_http=True).tls
    env = {
        "GRINDCELL_GATEWAY_HOST": "10.0.0.5",
        "GRINDCELL_GATEWAY_DATA_DIR": str(tmp_path),
        "PATH": "/usr/bin:/bin",
    }
    refused = subprocess.run(
        [sys.executable, "-m", "services.gateway", "--check-config"],
        cwd=ROOT,
        env={**env, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert refused.returncode == 2 and "GRINDCELL_GATEWAY_HOST: 10.0.0.5 is not loopback" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1


def test_the_gateway_serves_https_with_its_certificate(tmp_path: Path, attack_tally: AttackTally) -> None:
    cert, key = _certificate(tmp_path)
    port = free_port()
    for served in serve(tmp_path / "tls", port, (cert, key)):
        conn = served.connection()
        assert request(conn, "GET", "/healthz")[0] == 200
        status, _, _ = request(conn, "GET", "/v1/calibration-jobs", headers=served.headers("read"))
        assert status == 200
        conn.close()  # an open keep-alive connection holds up the child's shutdown
        plain = Served(port, served.keys, served.log)
        with pytest.raises(OSError):  # http.client.RemoteDisconnected / BadStatusLine are OSErrors or not
            try:
                request(plain.connection(1.0), "GET", "/healthz")
            except Exception as exc:
                raise OSError(str(exc)) from exc
        attack_tally.tried(3)
