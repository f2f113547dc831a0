"""A calibration job in profiles mode against the emulated RWS 1.0 controller: the robot adapter
drives it over RWS (no ``GRINDCELL_ROBOT_EGM_TARGET``), each sweep is ``GcServer``'s sweep request
run by the emulator on its simulated robot, and the EGM stream comes from the controller itself
(``python -m emulators.abb_rws --egm``), as a real one configured per docs/scanners.md streams
it. The job calibrates as the one against the simulated robot does
(``test_profiles_job.py``, whose poses, tolerances and references this reuses)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import Cell
from test_profiles_job import (
    DIAMETER_TOLERANCE_MM,
    MAX_DELAY_S,
    N_POSES,
    ROBOT_CLOCK,
    SCANNER_CLOCK,
    SWEEP_S,
    _on_the_plane,
    compare_with_the_area_scanner,
)
from tests_integration_support import CELL, free_base_port

from schemas.jobs import StartCalibration
from schemas.motion import MoveReply, MoveRequest
from schemas.scan import ScanReply, ScanRequest
from schemas.topics import Topics
from services.bus import bus_session, request
from services.cell.client import JobFollower, submit
from services.cell.launcher import Launcher
from services.cell.ports import free_port
from services.cell.rws_emulator import RwsEmulator
from services.cell.scanner_url import scanner_env

# The estimated scanner latency within 5 ms of the emulated one.
pytestmark = pytest.mark.serial


@pytest.fixture
def rws_profiles_cell(tmp_path: Path) -> Iterator[Cell]:
    egm_port = free_port()  # a TCP pick; UDP on the same number is free as well in practice
    robot = {"GRINDCELL_ROBOT_TIME_SCALE": "0.05"}
    emulator = RwsEmulator(
        "rws1",
        robot,
        log=tmp_path / "emulator.log",
        egm=f"127.0.0.1:{egm_port}",
        egm_clock_offset=ROBOT_CLOCK,
    ).start()
    base = free_base_port()
    env = {
        "GRINDCELL_LEASE_MS": "1000",
        "GRINDCELL_REQUEST_TIMEOUT_S": "10",
        "GRINDCELL_SOLVER_ARCHIVE_DIR": str(tmp_path / "runs"),
        "GRINDCELL_SOLVER_SCAN_TIMEOUT_S": "30",
        "GRINDCELL_SOLVER_DIAMETER_TOLERANCE_MM": str(DIAMETER_TOLERANCE_MM),
        "GRINDCELL_DATA_DIR": str(tmp_path / "store"),
        **robot,
        **emulator.robot_env(),
        **scanner_env(
            f"profiles://127.0.0.1:{egm_port}?sweep_s={SWEEP_S}&max_delay_ms={1e3 * MAX_DELAY_S:.0f}"
        ),
        "GRINDCELL_SCANNER_PROFILER_CLOCK_OFFSET_S": str(SCANNER_CLOCK),
    }
    services = ("robot_adapter", "scanner_adapter", "calibration_solver")
    launcher = Launcher(
        CELL,
        base,
        services,
        extra_env=env,
        max_restarts=0,
        log_dir=tmp_path / "logs",
        secure=False,  # the deploy ACL has no robot/sweep grants yet (see docs/scanners.md)
    )
    try:
        launcher.start()
        with bus_session(launcher.client_settings("operator", lease_ms=1000)) as session:
            c = Cell(launcher, session, Topics(CELL), tmp_path / "runs", tmp_path / "store", base)
            c.wait_alive(services)
            yield c
    finally:
        launcher.stop()
        emulator.stop()


def test_profiles_job_against_the_emulated_rws1_controller(rws_profiles_cell: Cell) -> None:
    cell = rws_profiles_cell
    poses = _on_the_plane(N_POSES, 4)
    follower = JobFollower(cell.session, cell.topics)
    submit(cell.session, cell.topics, StartCalibration(job_id="rws", poses=poses, seed=5))
    result = follower.wait("rws", timeout_s=240.0)
    follower.close()
    assert result.state == "succeeded", result.error
    assert result.result is not None

    q = compare_with_the_area_scanner(result, poses, "RWS 1.0 emulator")
    np.testing.assert_allclose(q, np.array(poses), rtol=0, atol=1e-12)  # RWS: degrees losslessly

    # One more sweep: the latency the scanner estimates from the controller's stream is the
    # clocks' 12.1 ms (the request-to-start lag of the RWS sweep is inside it: a few ms at most).
    request(cell.session, cell.topics.robot_move, MoveRequest(request_id="m", q=poses[0]), (MoveReply,), 30.0)
    reply = request(cell.session, cell.topics.scanner_scan, ScanRequest(request_id="s"), (ScanReply,), 60.0)
    print(reply.message.source)
    latency = re.match(r"profiles: latency (\d+\.\d+) ms", reply.message.source)
    assert latency is not None, reply.message.source
    assert abs(float(latency.group(1)) - 1e3 * (ROBOT_CLOCK - SCANNER_CLOCK)) < 5.0
