"""Start the emulated ABB controller (``python -m emulators.abb_rws``) as a process and talk to its
switches — for the tests and the demo. Nothing here imports the emulator: it is a separate
program on loopback, found by module name, that the robot adapter reaches over the wire only."""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType

from services.cell.readiness import startup_budget_s


class EmulatorError(RuntimeError):
    """The emulator did not come up, or did not acknowledge a switch."""


class RwsEmulator:
    """One emulated controller: ``version`` ``rws1`` (HTTP, digest) or ``rws2`` (HTTPS, basic).

    ``env`` is added to this process's environment: the ``GRINDCELL_ROBOT_*`` variables of the
    simulated robot it runs (the same the simulated robot adapter reads). ``egm`` ``HOST:PORT``:
    the controller streams its motion there as EGM, its clock ``egm_clock_offset`` s ahead of
    this host's. After :meth:`start`, :attr:`url` is ``abb-rws1://127.0.0.1:PORT`` and :attr:`ca`
    the certificate of RWS 2.0.
    """

    def __init__(
        self,
        version: str,
        env: Mapping[str, str] | None = None,
        *,
        user: str = "Default User",
        password: str = "robotics",
        log: Path | None = None,
        egm: str | None = None,
        egm_clock_offset: float = 0.0,
    ) -> None:
        self.version = version
        self.env = {**os.environ, **(env or {})}
        self.user, self.password = user, password
        self.log = log
        self.egm, self.egm_clock_offset = egm, egm_clock_offset
        self.url = ""
        self.ca: Path | None = None
        self._process: subprocess.Popen[str] | None = None

    def robot_env(self) -> dict[str, str]:
        """The robot adapter's environment for this controller (URL, user, certificate, truth)."""
        env = {
            "GRINDCELL_ROBOT_URL": self.url,
            "GRINDCELL_ROBOT_RWS_USER": self.user,
            "GRINDCELL_ROBOT_RWS_PASSWORD": self.password,
            "GRINDCELL_ROBOT_SIMULATION_TRUTH": "true",
        }
        if self.ca is not None:
            env["GRINDCELL_ROBOT_RWS_CA"] = str(self.ca)
        return env

    def start(self) -> RwsEmulator:
        """Start and wait for the readiness line (deadline grows with the machine's load)."""
        command = [sys.executable, "-m", "emulators.abb_rws", "--version", self.version]
        command += ["--user", self.user, "--password", self.password]
        if self.egm is not None:
            command += ["--egm", self.egm, "--egm-clock-offset", repr(self.egm_clock_offset)]
        if self.log is not None:
            self.log.parent.mkdir(parents=True, exist_ok=True)
        with open(os.devnull if self.log is None else self.log, "ab") as stderr:
            self._process = subprocess.Popen(
                command, env=self.env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr, text=True
            )
        line = self._line(startup_budget_s(1))
        try:
            ready = json.loads(line)
            self.url = str(ready["url"])
            self.ca = None if ready.get("ca") is None else Path(ready["ca"])
        except (ValueError, KeyError, TypeError):
            self.stop()
            raise EmulatorError(f"RWS emulator: expected its readiness line, got {line!r}") from None
        return self

    def _line(self, timeout_s: float) -> str:
        assert self._process is not None and self._process.stdout is not None
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._process.stdout], [], [], max(left, 0.0))
            if ready:
                line = self._process.stdout.readline()
                if not line:
                    where = "" if self.log is None else f" (its log: {self.log})"
                    raise EmulatorError(f"RWS emulator exited with {self._process.wait()}{where}")
                return line.strip()
            if left <= 0:
                raise EmulatorError(f"RWS emulator: no answer within {timeout_s:.0f} s")

    def switch(self, word: str) -> None:
        """Apply a switch (``manual``, ``motors-off``, ``mastership-held``, ``rapid-stopped``,
        ``drop``, ``drop-after-moves N``, ``auth-fail`` and their opposites) and wait for its ``ok``."""
        assert self._process is not None and self._process.stdin is not None
        self._process.stdin.write(word + "\n")
        self._process.stdin.flush()
        answer = self._line(10.0)
        if answer != f"ok {word}":
            raise EmulatorError(f"RWS emulator: switch {word!r}: {answer}")

    def stop(self) -> int | None:
        """Close its stdin (it exits), SIGKILL after 5 s; its exit code."""
        if self._process is None:
            return None
        process, self._process = self._process, None
        if process.stdin is not None:
            process.stdin.close()
        try:
            return process.wait(5.0)
        except subprocess.TimeoutExpired:
            process.kill()
            return process.wait()

    def __enter__(self) -> RwsEmulator:
        return self.start()

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()
