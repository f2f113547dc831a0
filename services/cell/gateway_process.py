"""The gateway as a child process on loopback (the demo and the integration tests start it so)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import httpx

from services.cell.readiness import Child, startup_budget_s, wait_ready


class GatewayProcess:
    """``python -m services.gateway`` joined to a cell's peers at ``connect``, on ``port``.

    ``command``: the interpreter's arguments that start it (default ``-m services.gateway``;
    ``-m services.cli gateway`` is the same server through the ``grindcell`` command)."""

    def __init__(
        self,
        cell_id: str,
        port: int,
        data_dir: Path,
        connect: Sequence[str],
        admin_key: str,
        extra_env: Mapping[str, str] | None = None,
        log: Path | None = None,
        command: Sequence[str] = ("-m", "services.gateway"),
    ) -> None:
        self.command = [sys.executable, *command]
        self.url = f"http://127.0.0.1:{port}"
        #: The file the gateway's stdout and stderr are appended to (None: this process's own).
        self.log = log
        self.env = {
            **os.environ,
            "GRINDCELL_CELL_ID": cell_id,
            "GRINDCELL_MODE": "peer",
            "GRINDCELL_CONNECT": "[" + ",".join(f'"{e}"' for e in connect) + "]",
            "GRINDCELL_LISTEN": "[]",
            "GRINDCELL_MULTICAST_SCOUTING": "false",
            "GRINDCELL_GATEWAY_PORT": str(port),
            "GRINDCELL_GATEWAY_DATA_DIR": str(data_dir),
            "GRINDCELL_GATEWAY_BOOTSTRAP_KEY": admin_key,
            **(extra_env or {}),
        }
        self.process: subprocess.Popen[bytes] | None = None

    def launch(self) -> Child:
        """Start the process (without waiting for it)."""
        command = self.command
        if self.log is None:
            self.process = subprocess.Popen(command, env=self.env)
        else:
            self.log.parent.mkdir(parents=True, exist_ok=True)
            with self.log.open("ab") as out:
                self.process = subprocess.Popen(command, env=self.env, stdout=out, stderr=subprocess.STDOUT)
        return Child("gateway", self.process, self.log)

    def answers(self) -> bool:
        """Does ``/healthz`` answer 200 now?"""
        try:
            return httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200
        except httpx.TransportError:
            return False

    def start(self, timeout_s: float | None = None) -> float:
        """Start the process and wait until ``/healthz`` answers; the seconds that took.

        ``timeout_s`` defaults to :func:`~services.cell.readiness.startup_budget_s` of one process
        (it grows with the machine's load); :class:`~services.cell.readiness.StartupError` if the
        gateway exits first or does not answer by then, naming its log.
        """
        child = self.launch()
        budget = startup_budget_s(1) if timeout_s is None else timeout_s
        return wait_ready([child], lambda: {"gateway"} if self.answers() else set(), budget, "answering")

    def kill(self) -> None:
        """SIGKILL (a crash: nothing is flushed or undeclared)."""
        if self.process is not None:
            self.process.kill()
            self.process.wait()

    def stop(self, timeout_s: float = 8.0) -> int | None:
        """SIGTERM, wait up to ``timeout_s``, then SIGKILL; the exit code."""
        if self.process is None or self.process.poll() is not None:
            return None if self.process is None else self.process.returncode
        self.process.send_signal(signal.SIGTERM)
        try:
            return self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return self.process.wait()
