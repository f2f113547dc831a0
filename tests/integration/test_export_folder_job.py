"""A calibration job through a cell whose scanner is the vendor-export folder, answered by the
emulated scanner software (a real process): a missed trigger fails the job clearly within 2 s of
the scan's timeout with nothing stored, and the next job succeeds."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from cell_processes import stored_nothing
from conftest import Cell
from tests_integration_support import CELL, free_base_port, joint_targets

from schemas.jobs import ProgressEvent, StartCalibration
from schemas.topics import Topics
from services.bus import BusSettings, bus_session
from services.cell.client import JobFollower, submit
from services.cell.launcher import Launcher, endpoints
from services.cell.scanner_url import scanner_env


@pytest.fixture
def export_cell(tmp_path: Path) -> Iterator[tuple[Cell, Path]]:
    folder = tmp_path / "export"
    folder.mkdir()
    vendor = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "emulators.scanner_export",
            str(folder),
            "--from-trigger-pose",
            "--ignore",
            "3",
        ]
    )
    (folder / "000000.trigger").write_text('{"trigger": 0, "request_id": "ready", "pose": null}')
    deadline = time.monotonic() + 60.0
    while not (folder / "000000.ply").exists():  # the vendor process is up; numbering continues at 1
        assert time.monotonic() < deadline and vendor.poll() is None, "the emulated vendor did not start"
        time.sleep(0.05)
    base = free_base_port()
    env = {
        "GRINDCELL_LEASE_MS": "1000",
        "GRINDCELL_ROBOT_TIME_SCALE": "0.05",
        "GRINDCELL_SOLVER_ARCHIVE_DIR": str(tmp_path / "runs"),
        "GRINDCELL_SOLVER_SCAN_TIMEOUT_S": "20",
        "GRINDCELL_DATA_DIR": str(tmp_path / "store"),
        **scanner_env(f"export-folder://{folder}?timeout_s=1"),
    }
    services = ("robot_adapter", "scanner_adapter", "calibration_solver")
    launcher = Launcher(
        CELL, base, services, extra_env=env, max_restarts=0, log_dir=tmp_path / "logs", secure=False
    )
    launcher.start()
    settings = BusSettings(cell_id=CELL, connect=tuple(endpoints(base, services)), lease_ms=1000)
    try:
        with bus_session(settings) as session:
            c = Cell(launcher, session, Topics(CELL), tmp_path / "runs", tmp_path / "store", base)
            c.wait_alive(services)
            yield c, folder
    finally:
        launcher.stop()
        vendor.terminate()
        vendor.wait(5)


def test_missed_trigger_fails_the_job_and_the_next_job_works(export_cell: tuple[Cell, Path]) -> None:
    cell, folder = export_cell
    follower = JobFollower(cell.session, cell.topics)
    last_progress = [time.monotonic()]

    def seen(event: ProgressEvent) -> None:
        last_progress[0] = time.monotonic()

    submit(cell.session, cell.topics, StartCalibration(job_id="x1", poses=joint_targets(6, 3)))
    result = follower.wait("x1", timeout_s=60.0, on_progress=seen)
    assert result.state == "failed"
    assert "no scan file 000003" in (result.error or "") and str(folder) in (result.error or "")
    assert time.monotonic() - last_progress[0] < 1.0 + 2.0  # the 1 s timeout, then the error within 2 s
    assert stored_nothing(cell.archive / "x1")
    submit(cell.session, cell.topics, StartCalibration(job_id="x2", poses=joint_targets(14, 4)))
    ok = follower.wait("x2", timeout_s=120.0)
    follower.close()
    assert ok.state == "succeeded", ok.error
    assert (cell.archive / "x2").exists()
