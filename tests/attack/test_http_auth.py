"""Auth probes on every operation of the running gateway: no key, an unknown key, a key without
the scope — never an answer other than 401/403 (and never a 5xx); and the key is checked before
any body is read (an anonymous 50 MB body was parsed for 4.35 s before its 401)."""

from __future__ import annotations

import json
import re
import socket
import time
from pathlib import Path

import pytest
from conftest import AttackTally
from http_served import Served, request

# The attack suite runs alone (see tests/attack/conftest.py).
pytestmark = pytest.mark.serial

#: The scope each operation needs, by its path prefix and method (what auth.require says).
_ADMIN = ("/v1/api-keys",)


def _operations(served: Served) -> list[tuple[str, str]]:
    _, _, data = request(served.connection(), "GET", "/openapi.json")
    spec = json.loads(data)
    out = []
    for path, item in spec["paths"].items():
        if not path.startswith("/v1/"):
            continue
        concrete = re.sub(r"\{[^}]+\}", "cell1", path)
        out += [(method.upper(), concrete) for method in item if method in ("get", "post", "delete", "put")]
    return out


def _needed(method: str, path: str) -> str:
    if path.startswith(_ADMIN):
        return "admin"
    return "read" if method == "GET" else "operate"


def test_every_operation_refuses_no_key_an_unknown_key_and_a_lesser_scope(
    gateway: Served, attack_tally: AttackTally
) -> None:
    operations = _operations(gateway)
    assert len(operations) >= 30
    conn = gateway.connection()
    tried, server_errors, bypasses = 0, 0, []
    for method, path in operations:
        probes: list[tuple[dict[str, str], int]] = [
            ({}, 401),
            ({"X-API-Key": "gck_" + "A" * 43}, 401),
            ({"X-API-Key": ""}, 401),
            ({"X-API-Key": gateway.keys["operate"][:-1]}, 401),
        ]
        needed = _needed(method, path)
        lesser = {"read": None, "operate": "read", "admin": "operate"}[needed]
        if lesser is not None:
            probes.append(({"X-API-Key": gateway.keys[lesser]}, 403))
        for headers, expected in probes:
            body = b"{}" if method == "POST" else None
            status, _, _ = request(conn, method, path, body, {**headers, "Content-Type": "application/json"})
            tried += 1
            server_errors += status >= 500
            if status != expected or status >= 500:
                bypasses.append((method, path, headers.get("X-API-Key", "")[:8], status))
    attack_tally.tried(tried, server_errors=server_errors)
    assert server_errors == 0 and not bypasses, bypasses


def _declared_body(served: Served, headers: str, size: int) -> tuple[float, bytes]:
    """Send only the headers of a POST declaring ``size`` bytes; the time to the answer and its head."""
    with socket.create_connection(("127.0.0.1", served.port), timeout=10) as sock:
        head = (
            f"POST /v1/calibration-jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
            f"Content-Length: {size}\r\n{headers}\r\n"
        )
        start = time.perf_counter()
        sock.sendall(head.encode() + b"[" + b"0," * 1000)  # a start of the body, never the rest
        answer = sock.recv(4096)
        elapsed = time.perf_counter() - start
        while b"\r\n\r\n" not in answer or not answer.rstrip().endswith(b"}"):
            more = sock.recv(4096)  # the problem document may follow the head in its own packet
            if not more:
                break
            answer += more
        return elapsed, answer


def test_an_anonymous_50_mb_body_is_refused_before_it_is_read(
    gateway: Served, attack_tally: AttackTally
) -> None:
    elapsed, answer = _declared_body(gateway, "", 50_000_000)
    assert answer.startswith(b"HTTP/1.1 401") and elapsed < 0.5, (elapsed, answer[:200])
    elapsed, answer = _declared_body(gateway, "X-API-Key: gck_unknown\r\n", 50_000_000)
    assert answer.startswith(b"HTTP/1.1 401") and elapsed < 0.5
    # With a valid key the body limit refuses it, still unread.
    elapsed, answer = _declared_body(gateway, f"X-API-Key: {gateway.keys['operate']}\r\n", 50_000_000)
    assert answer.startswith(b"HTTP/1.1 413") and elapsed < 0.5
    assert b"1048576" in answer  # the JSON body limit is named
    attack_tally.tried(3)


def test_a_streamed_body_past_the_limit_is_refused_with_413(
    gateway: Served, attack_tally: AttackTally
) -> None:
    conn = gateway.connection()
    chunks = (b"[" + b"0," * 50_000 for _ in range(30))  # 3 MB without a Content-Length
    conn.putrequest("POST", "/v1/calibration-jobs")
    for k, v in {
        **gateway.headers(),
        "Content-Type": "application/json",
        "Transfer-Encoding": "chunked",
    }.items():
        conn.putheader(k, v)
    conn.endheaders()
    try:
        for chunk in chunks:
            conn.send(f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n")
        conn.send(b"0\r\n\r\n")
    except OSError:
        pass  # the gateway may stop reading once it has answered
    reply = conn.getresponse()
    assert reply.status == 413 and b"limit" in reply.read()
    attack_tally.tried(1, server_errors=int(reply.status >= 500))


def test_health_and_the_openapi_document_need_no_key(gateway: Served, tmp_path: Path) -> None:
    conn = gateway.connection()
    assert request(conn, "GET", "/healthz")[0] == 200
    assert request(conn, "GET", "/openapi.json")[0] == 200
