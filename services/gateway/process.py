"""The gateway as a child process on loopback (the demo and the integration tests start it so)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import httpx


class GatewayProcess:
    """``python -m services.gateway`` joined to a cell's peers at ``connect``, on ``port``."""

    def __init__(
        self,
        cell_id: str,
        port: int,
        data_dir: Path,
        connect: Sequence[str],
        admin_key: str,
        extra_env: Mapping[str, str] | None = None,
    ) -> None:
        self.url = f"http://127.0.0.1:{port}"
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

    def start(self, timeout_s: float = 30.0) -> None:
        """Start the process and wait until ``/healthz`` answers."""
        self.process = subprocess.Popen([sys.executable, "-m", "services.gateway"], env=self.env)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"the gateway exited with {self.process.returncode} while starting")
            try:
                if httpx.get(f"{self.url}/healthz", timeout=1.0).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"the gateway did not answer on {self.url} within {timeout_s:g} s")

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
