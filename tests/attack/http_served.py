"""A gateway under uvicorn in a child process, for the HTTP attacks: real sockets, real keep-alive,
and an event loop whose stalls a client in this process can time without sharing its GIL.

The child runs ``python tests/attack/http_served.py DATA_DIR PORT [CERT KEY]``: the gateway app on
``127.0.0.1:PORT`` over a fake bus without a solver (jobs are stored and wait queued; nothing
moves), whose robot-state read raises an exception with a secret in its text — the one way left
to make the gateway answer 500. Its log (JSON lines) goes to ``DATA_DIR/gateway.log``.
"""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import ssl
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
GATEWAY_TESTS = ROOT / "tests" / "gateway"
#: The child's upload limit: the largest upload the stall test parses.
UPLOAD_LIMIT = 2 << 20
#: The text of the exception behind the child's 500: it must never reach a client.
SECRET = "s3cret-internal-state-0xdeadbeef"
ROBOT_STATE = "/v1/cells/cell1/robot/state"


@dataclass
class Served:
    """A running child gateway: where it listens, its keys by scope, its log."""

    port: int
    keys: dict[str, str]
    log: Path
    context: ssl.SSLContext | None = None

    def connection(self, timeout_s: float = 30.0) -> http.client.HTTPConnection:
        """A new keep-alive connection to the gateway."""
        if self.context is not None:
            return http.client.HTTPSConnection(
                "127.0.0.1", self.port, timeout=timeout_s, context=self.context
            )
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout_s)

    def headers(self, scope: str | None = "operate", **extra: str) -> dict[str, str]:
        """Request headers with the key of ``scope`` (None: no key)."""
        base = {} if scope is None else {"X-API-Key": self.keys[scope]}
        return {**base, **extra}


def request(
    conn: http.client.HTTPConnection,
    method: str,
    path: str,
    body: bytes | None = None,
    headers: dict[str, str] | None = None,
) -> tuple[int, dict[str, str], bytes]:
    """One request on ``conn``: status, headers (lower-case names) and body."""
    conn.request(method, path, body=body, headers=headers or {})
    reply = conn.getresponse()
    data = reply.read()
    return reply.status, {k.lower(): v for k, v in reply.getheaders()}, data


def send_json(
    conn: http.client.HTTPConnection, method: str, path: str, doc: Any, headers: dict[str, str]
) -> tuple[int, dict[str, Any]]:
    """A JSON request; the status and the decoded answer."""
    status, _, data = request(
        conn, method, path, json.dumps(doc).encode(), {**headers, "Content-Type": "application/json"}
    )
    return status, json.loads(data) if data else {}


def serve(tmp: Path, port: int, tls: tuple[Path, Path] | None = None) -> Iterator[Served]:
    """Start the child on ``port``, wait for ``/healthz``, make a read and an operate key; stop it after."""
    sys.path.insert(0, str(GATEWAY_TESTS))
    from gateway_helpers import ADMIN_KEY

    env = {k: v for k, v in os.environ.items() if not k.startswith("GRINDCELL_")}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(GATEWAY_TESTS)])
    args = [sys.executable, str(Path(__file__)), str(tmp), str(port), *(str(p) for p in tls or ())]
    log = tmp / "gateway.log"
    tmp.mkdir(parents=True, exist_ok=True)
    with log.open("wb") as out:
        child = subprocess.Popen(args, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)
    context = None
    if tls is not None:
        context = ssl.create_default_context(cafile=str(tls[0]))
    served = Served(port, {"admin": ADMIN_KEY}, log, context)
    try:
        deadline = time.monotonic() + 60.0
        while True:
            with contextlib.suppress(OSError):  # not listening yet
                if request(served.connection(2.0), "GET", "/healthz")[0] == 200:
                    break
            if child.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the gateway did not start: {log.read_text(errors='replace')[-2000:]}")
            time.sleep(0.1)
        conn = served.connection()
        for scope in ("read", "operate"):
            doc = {"name": f"attack-{scope}", "scopes": [scope]}
            status, headers, _ = request(
                conn,
                "POST",
                "/v1/api-keys",
                json.dumps(doc).encode(),
                {"X-API-Key": ADMIN_KEY, "Content-Type": "application/json"},
            )
            assert status == 201
            served.keys[scope] = headers["x-api-key-secret"]
        conn.close()  # an open keep-alive connection holds up the child's shutdown
        yield served
    finally:
        child.terminate()
        try:
            child.wait(10)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def main(argv: list[str]) -> None:
    """The child: serve the gateway on ``argv`` = DATA_DIR PORT [CERT KEY] until terminated."""
    import uvicorn
    from fake_bus import FakeBus
    from gateway_helpers import ADMIN_KEY

    from schemas.motion import RobotState
    from services.gateway.app import create_app
    from services.gateway.settings import GatewaySettings
    from services.logs import setup_logging

    class FailingRobotBus(FakeBus):
        def robot_state(self) -> RobotState:
            raise RuntimeError(f"the adapter's reply was garbled: {SECRET}")

    data, port = Path(argv[0]), int(argv[1])
    cert, key = (Path(argv[2]), Path(argv[3])) if len(argv) == 4 else (None, None)
    settings = GatewaySettings(
        cell_id="cell1",
        gateway_data_dir=data / "gw",
        gateway_bootstrap_key=ADMIN_KEY,
        gateway_max_upload_bytes=UPLOAD_LIMIT,
        gateway_dispatch_interval_s=0.05,
        gateway_recovery_wait_s=0.2,
        gateway_tls_certificate=cert,
        gateway_tls_private_key=key,
    )
    setup_logging("INFO", "json", "gateway")
    bus = FailingRobotBus(data / "runs", alive=[])
    uvicorn.run(
        create_app(settings, lambda _: bus),
        host="127.0.0.1",
        port=port,
        log_config=None,
        log_level="warning",
        ssl_certfile=cert,
        ssl_keyfile=key,
    )


if __name__ == "__main__":
    main(sys.argv[1:])
