"""Waiting on readiness: a process that dies or never comes up is named with its log, the deadline
grows with the processes started and the load, and cell-demo fails in one line, not a traceback."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_helpers import run_cli

from services.cell import demo, readiness
from services.cell.readiness import Child, StartupError, startup_budget_s, wait_ready


def _child(tmp_path: Path, name: str, code: str) -> Child:
    log = tmp_path / f"{name}.log"
    with log.open("ab") as out:
        process = subprocess.Popen([sys.executable, "-c", code], stdout=out, stderr=subprocess.STDOUT)
    return Child(name, process, log)


def test_a_process_that_exits_is_named_with_its_code_log_and_last_words(tmp_path: Path) -> None:
    dead = _child(
        tmp_path, "robot_adapter", "import sys; print('GRINDCELL_LEASE_MS: not a number'); sys.exit(3)"
    )
    alive = _child(tmp_path, "scanner_adapter", "import time; time.sleep(30)")
    try:
        with pytest.raises(StartupError) as err:
            wait_ready([dead, alive], lambda: {"scanner_adapter"}, budget_s=60.0, what="on the bus")
    finally:
        alive.process.kill()
        alive.process.wait()
    message = str(err.value)
    assert message.startswith("robot_adapter exited with code 3 before it was on the bus")
    assert f"its log: {tmp_path / 'robot_adapter.log'}" in message
    assert message.endswith("it said: GRINDCELL_LEASE_MS: not a number")


def test_a_process_that_never_gets_ready_is_named_after_the_deadline(tmp_path: Path) -> None:
    slow = _child(tmp_path, "gateway", "import time; time.sleep(30)")
    t0 = time.monotonic()
    try:
        with pytest.raises(
            StartupError, match=r"^gateway not answering after 0 s \(deadline 0 s at a load of"
        ) as err:
            wait_ready([slow], set, budget_s=0.3, what="answering")
    finally:
        slow.process.kill()
        slow.process.wait()
    assert 0.3 <= time.monotonic() - t0 < 5.0
    assert str(err.value).endswith(f"gateway: its log: {tmp_path / 'gateway.log'}")


def test_ready_children_return_the_time_it_took(tmp_path: Path) -> None:
    child = _child(tmp_path, "calibration_solver", "import time; time.sleep(30)")
    t0 = time.monotonic()
    try:
        took = wait_ready(
            [child], lambda: {"calibration_solver"} if time.monotonic() - t0 > 0.2 else set(), 10.0
        )
    finally:
        child.process.kill()
        child.process.wait()
    assert 0.2 <= took < 5.0


def test_budget_grows_with_processes_and_load(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(readiness.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(readiness.os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert startup_budget_s(1, 10.0) == 10.0
    assert startup_budget_s(2, 10.0) == 10.0  # two start side by side on two cores
    assert startup_budget_s(5, 10.0) == 30.0
    monkeypatch.setattr(readiness.os, "getloadavg", lambda: (8.0, 8.0, 8.0))  # 4 per core
    assert startup_budget_s(5, 10.0) == 150.0


def test_cell_demo_names_the_service_that_did_not_come_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every cell service refuses its settings and exits; the gateway (its own lease) comes up.
    monkeypatch.setitem(demo.CELL_ENV, "GRINDCELL_LEASE_MS", "not-a-number")
    code, stdout, stderr = run_cli("cell-demo", "-o", tmp_path / "demo")
    assert code == 1, stdout + stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr
    assert lines[0].startswith("grindcell: cell-demo: ")
    assert "robot_adapter exited with code 2 before it was on the bus" in lines[0]
    assert f"its log: {tmp_path / 'demo' / 'logs' / 'robot_adapter.log'}" in lines[0]
    assert lines[0].endswith(
        "GRINDCELL_LEASE_MS: Input should be a valid integer, unable to parse string as an integer"
    )
