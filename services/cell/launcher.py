"""Start a cell's processes on loopback, watch them, restart crashed ones, stop them.

Secure (the default): a Zenoh router (:mod:`services.bus.router`) listens on
``tcp/127.0.0.1:<base_port>`` with the deployment's access-control policy
(:func:`services.bus.acl.loopback_router_config`) and a generated password per identity
(:mod:`services.cell.credentials`); every service, the gateway and the operator's commands join it
as authenticated clients, each allowed only its own keys (only the solver and the path
transformer may move the robot; only the solver may publish job events).

Development peer mode (``secure=False``, ``grindcell cell up --dev-peer-mode``): service ``i``
listens on ``tcp/127.0.0.1:<base_port + i>`` and connects to every other service's port, with no
authentication and no access control — any process on the host can then move the robot, answer
for a service and publish events. Clients connect to all ports: :func:`endpoints`.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import SecretStr

from schemas.topics import SERVICES, Service
from services.bus import BusSettings
from services.bus.acl import loopback_router_config
from services.cell.credentials import CellCredentials, cell_credentials, default_folder
from services.cell.readiness import Child, StartupError, startup_budget_s

log = logging.getLogger(__name__)

#: The services ``cell up`` starts: all of them.
DEFAULT_SERVICES: tuple[Service, ...] = SERVICES
#: SIGTERM → exit budget per service, s (then SIGKILL).
STOP_TIMEOUT_S = 5.0
#: The name the router process goes by (logs, exit codes).
ROUTER = "bus_router"


def endpoints(base_port: int, services: Sequence[Service] = DEFAULT_SERVICES) -> list[str]:
    """The listen endpoint of each service, in ``services`` order."""
    return [f"tcp/127.0.0.1:{base_port + SERVICES.index(s)}" for s in services]


def router_endpoint(base_port: int) -> str:
    """The secure cell's router endpoint."""
    return f"tcp/127.0.0.1:{base_port}"


def service_env(
    service: Service, cell_id: str, base_port: int, services: Sequence[Service], extra: Mapping[str, str]
) -> dict[str, str]:
    """The environment of ``service`` as a development peer: this process's, the bus settings,
    then ``extra``."""
    own = endpoints(base_port, [service])
    others = [e for e in endpoints(base_port, services) if e not in own]
    env = dict(os.environ)
    env.update(
        {
            "GRINDCELL_CELL_ID": cell_id,
            "GRINDCELL_MODE": "peer",
            "GRINDCELL_LISTEN": json.dumps(own),
            "GRINDCELL_CONNECT": json.dumps(others),
            "GRINDCELL_MULTICAST_SCOUTING": "false",
        }
    )
    env.update(extra)
    return env


def client_bus_env(base_port: int, identity: str, credentials: CellCredentials | None) -> dict[str, str]:
    """The bus variables of a process joining a local cell as ``identity``: an authenticated client
    of the router with ``credentials``, or (None) a development peer connecting to every service."""
    if credentials is None:
        return {
            "GRINDCELL_MODE": "peer",
            "GRINDCELL_CONNECT": json.dumps(endpoints(base_port)),
            "GRINDCELL_LISTEN": "[]",
            "GRINDCELL_MULTICAST_SCOUTING": "false",
        }
    return {
        "GRINDCELL_MODE": "client",
        "GRINDCELL_CONNECT": json.dumps([router_endpoint(base_port)]),
        "GRINDCELL_LISTEN": "[]",
        "GRINDCELL_MULTICAST_SCOUTING": "false",
        **credentials.env(identity),
    }


def client_settings(
    cell_id: str, base_port: int, identity: str, credentials: CellCredentials | None, **fields: object
) -> BusSettings:
    """Bus settings for a session in this process joining a local cell as ``identity`` (see
    :func:`client_bus_env`); ``fields`` override any setting."""
    if credentials is None:
        return BusSettings(cell_id=cell_id, connect=tuple(endpoints(base_port)), **fields)  # type: ignore[arg-type]
    return BusSettings(
        cell_id=cell_id,
        mode="client",
        connect=(router_endpoint(base_port),),
        username=identity,
        password=SecretStr(credentials.password(identity)),
        **fields,  # type: ignore[arg-type]
    )


@dataclass
class Managed:
    """One supervised process: a service (``python -m services.<name>``) or the bus router."""

    service: str
    env: dict[str, str]
    process: subprocess.Popen[bytes] | None = None
    restarts: list[float] = field(default_factory=list)
    #: The file its stdout and stderr are appended to (None: this process's own).
    log: Path | None = None
    #: The command (default: the service's module).
    command: list[str] | None = None

    def start(self) -> None:
        command = self.command or [sys.executable, "-m", f"services.{self.service}"]
        if self.log is None:
            self.process = subprocess.Popen(command, env=self.env)
        else:
            self.log.parent.mkdir(parents=True, exist_ok=True)
            with self.log.open("ab") as out:
                self.process = subprocess.Popen(command, env=self.env, stdout=out, stderr=subprocess.STDOUT)
        log.info("started %s (pid %d)", self.service, self.process.pid)


class Launcher:
    """Supervises the processes of a cell.

    A process that exits on its own is restarted, at most ``max_restarts`` times per minute;
    beyond that it is reported and left down. With ``log_dir`` each process's output goes to
    ``<log_dir>/<service>.log``. ``secure`` (default) puts a router with access control and a
    password per identity (kept in ``credentials``, default
    :func:`~services.cell.credentials.default_folder`) in front of the services; ``secure=False`` is
    the development peer mode (see the module docstring for what it gives up).
    """

    def __init__(
        self,
        cell_id: str,
        base_port: int,
        services: Sequence[Service] = DEFAULT_SERVICES,
        extra_env: Mapping[str, str] | None = None,
        max_restarts: int = 3,
        log_dir: Path | None = None,
        *,
        secure: bool = True,
        credentials: Path | None = None,
    ) -> None:
        self.cell_id = cell_id
        self.base_port = base_port
        self.credentials = cell_credentials(credentials or default_folder(cell_id)) if secure else None
        self.managed: list[Managed] = []
        if self.credentials is not None:
            config = self.credentials.folder / "router.json"
            config.write_text(
                json.dumps(loopback_router_config(base_port, self.credentials.users_file)), encoding="utf-8"
            )
            self.managed.append(
                Managed(
                    ROUTER,
                    dict(os.environ),
                    log=None if log_dir is None else log_dir / f"{ROUTER}.log",
                    command=[sys.executable, "-m", "services.bus.router", str(config)],
                )
            )
        for s in services:
            env = (
                service_env(s, cell_id, base_port, services, extra_env or {})
                if self.credentials is None
                else {
                    **os.environ,
                    "GRINDCELL_CELL_ID": cell_id,
                    **client_bus_env(base_port, s, self.credentials),
                    **(extra_env or {}),
                }
            )
            self.managed.append(Managed(s, env, log=None if log_dir is None else log_dir / f"{s}.log"))
        self.max_restarts = max_restarts
        self._stop = False

    def client_env(self, identity: str) -> dict[str, str]:
        """The bus variables of another process (the gateway) joining this cell as ``identity``."""
        return {
            "GRINDCELL_CELL_ID": self.cell_id,
            **client_bus_env(self.base_port, identity, self.credentials),
        }

    def client_settings(self, identity: str = "operator", **fields: object) -> BusSettings:
        """Bus settings of a session in this process joining the cell as ``identity``."""
        return client_settings(self.cell_id, self.base_port, identity, self.credentials, **fields)

    def start(self) -> None:
        """Start every process (the router first, and the services once it listens)."""
        for m in self.managed:
            m.start()
            if m.service == ROUTER:
                self._wait_router(m)

    def _wait_router(self, router: Managed) -> None:
        assert router.process is not None
        budget = startup_budget_s(1)
        deadline = time.monotonic() + budget
        while True:
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", self.base_port)) == 0:
                    return
            code = router.process.poll()
            if code is not None or time.monotonic() > deadline:
                what = (
                    f"exited with code {code}" if code is not None else f"not listening after {budget:.0f} s"
                )
                where = (
                    f"its log: {router.log}" if router.log is not None else "its output went to this terminal"
                )
                raise StartupError(f"{ROUTER} {what} on port {self.base_port} ({where})")
            time.sleep(0.05)

    def children(self) -> list[Child]:
        """The running services, by name, with their logs (to wait on their readiness)."""
        return [
            Child(m.service, m.process, m.log)
            for m in self.managed
            if m.process is not None and m.service != ROUTER
        ]

    def process(self, service: str) -> subprocess.Popen[bytes]:
        """The current process of ``service``."""
        for m in self.managed:
            if m.service == service and m.process is not None:
                return m.process
        raise KeyError(service)

    def check(self) -> list[str]:
        """Restart (or give up on) processes that exited; returns one line per event."""
        events = []
        now = time.monotonic()
        for m in self.managed:
            if m.process is None or m.process.poll() is None:
                continue
            code = m.process.returncode
            m.restarts = [t for t in m.restarts if now - t < 60.0]
            if len(m.restarts) >= self.max_restarts:
                n = self.max_restarts
                events.append(f"{m.service} exited with {code}; restarted {n}× in a minute, left down")
                m.process = None
                continue
            events.append(f"{m.service} exited with {code}; restarting")
            m.restarts.append(now)
            m.start()
            if m.service == ROUTER:
                self._wait_router(m)
        for e in events:
            log.warning("%s", e)
        return events

    def run(self, poll_s: float = 0.5) -> None:
        """Start, watch until SIGTERM/SIGINT, then stop."""

        def stop(signum: int, frame: object) -> None:
            self._stop = True

        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)
        self.start()
        try:
            while not self._stop:
                time.sleep(poll_s)
                self.check()
        finally:
            self.stop()

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> dict[str, int | None]:
        """SIGTERM every service, wait up to ``timeout_s``, SIGKILL the rest, then the router the
        same way (the services leave the bus through it); exit codes by process."""
        services = [m for m in self.managed if m.service != ROUTER]
        codes = self._stop_all(services, timeout_s)
        return {**codes, **self._stop_all([m for m in self.managed if m.service == ROUTER], timeout_s)}

    @staticmethod
    def _stop_all(managed: list[Managed], timeout_s: float) -> dict[str, int | None]:
        alive = [m for m in managed if m.process is not None and m.process.poll() is None]
        for m in alive:
            assert m.process is not None
            m.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        codes: dict[str, int | None] = {}
        for m in managed:
            if m.process is None:
                codes[m.service] = None
                continue
            try:
                codes[m.service] = m.process.wait(max(deadline - time.monotonic(), 0.0))
            except subprocess.TimeoutExpired:
                log.warning("%s did not exit within %.0f s; killing it", m.service, timeout_s)
                m.process.kill()
                codes[m.service] = m.process.wait()
        return codes
