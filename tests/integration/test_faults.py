"""Faults across real processes: a killed, frozen or restarted adapter, bad messages, SIGTERM."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from libcal import MeasurementVolume
from libcal.planning import physical_poses
from libcal.simulation import paper_cell
from schemas.jobs import StartCalibration
from schemas.motion import MoveRequest, RobotState, StateRequest
from schemas.scan import ScanReply, ScanRequest
from services.bus import RemoteError, live_services, request
from services.cell.client import JobFollower, submit


def _poses(n: int) -> tuple[tuple[float, ...], ...]:
    _, nominal = paper_cell()
    q = physical_poses(nominal, MeasurementVolume(), n, np.random.default_rng(11))
    return tuple(tuple(float(x) for x in row) for row in q)


def _wait_progress(follower: JobFollower, job_id: str) -> None:
    """Block until the job has measured its first pose."""
    seen = []
    deadline = time.monotonic() + 15
    while not seen and time.monotonic() < deadline:
        event = follower._events.get(timeout=15)
        if event.job_id == job_id and getattr(event, "pose_index", None) is not None:
            seen.append(event)
    assert seen


def test_killed_scanner_fails_the_job_fast_and_a_restart_recovers(cell) -> None:
    follower = JobFollower(cell.session, cell.topics)
    submit(cell.session, cell.topics, StartCalibration(job_id="k1", poses=_poses(40)))
    _wait_progress(follower, "k1")
    scanner = cell.launcher.process("scanner_adapter")
    scanner.kill()
    t0 = time.monotonic()
    result = follower.wait("k1", timeout_s=5.0)
    assert time.monotonic() - t0 < 2.0
    assert result.state == "failed"
    assert "scanner_adapter" in (result.error or "")
    cell.launcher.max_restarts = 1
    scanner.wait(timeout=5.0)  # reaped, so the launcher's poll sees the exit however loaded the machine
    assert cell.launcher.check() == ["scanner_adapter exited with -9; restarting"]
    cell.wait_alive()
    submit(cell.session, cell.topics, StartCalibration(job_id="k2", poses=_poses(14)))
    assert follower.wait("k2", timeout_s=30.0).state == "succeeded"
    follower.close()


def test_a_frozen_adapter_is_detected_within_the_lease(cell) -> None:
    robot = cell.launcher.process("robot_adapter")
    os.kill(robot.pid, signal.SIGSTOP)
    try:
        t0 = time.monotonic()
        while "robot_adapter" in live_services(cell.session, cell.topics, 0.3):
            assert time.monotonic() - t0 < 2.5, "frozen robot adapter still listed after the 1 s lease"
            time.sleep(0.1)
        assert time.monotonic() - t0 < 2.5
    finally:
        os.kill(robot.pid, signal.SIGCONT)


def test_out_of_limit_move_is_refused_and_the_job_reports_it(cell) -> None:
    _, nominal = paper_cell()
    bad = np.array(_poses(13))
    bad[5, 2] = nominal.robot.joint_limits[2, 1] + 0.2
    with (
        cell.open_as("calibration_solver") as solver,
        pytest.raises(RemoteError, match=r"joint 3 target .* outside its limits"),
    ):
        request(
            solver,
            cell.topics.robot_move,
            MoveRequest(request_id="m", q=tuple(bad[5])),
            (RobotState,),
            5.0,
        )
    follower = JobFollower(cell.session, cell.topics)
    submit(cell.session, cell.topics, StartCalibration(job_id="o1", poses=tuple(map(tuple, bad))))
    result = follower.wait("o1", timeout_s=30.0)
    assert result.state == "failed"
    assert "refused" in (result.error or "") and "joint 3" in (result.error or "")
    follower.close()


def test_malformed_and_wrong_version_requests_are_rejected_and_service_keeps_serving(cell) -> None:
    with cell.open_as("calibration_solver") as solver:
        for payload in (b"\x00garbage", b'{"schema_id": "grindcell.scan-request/9", "request_id": "x"}'):
            replies = list(solver.get(cell.topics.scanner_scan, payload=payload, timeout=5.0))
            assert replies[0].err is not None
            assert b"bad-request" in replies[0].err.payload.to_bytes()
        reply = request(solver, cell.topics.scanner_scan, ScanRequest(request_id="ok"), (ScanReply,), 10.0)
    assert reply.arrays["points"].shape[1] == 3
    state = request(cell.session, cell.topics.robot_state, StateRequest(request_id="s"), (RobotState,), 5.0)
    assert len(state.message.q) == 6


def test_every_service_exits_within_5_s_of_sigterm(cell) -> None:
    t0 = time.monotonic()
    codes = cell.launcher.stop(timeout_s=5.0)
    assert time.monotonic() - t0 < 5.0
    assert codes == {
        "robot_adapter": 0,
        "scanner_adapter": 0,
        "calibration_solver": 0,
        "path_transformer": 0,
        "bus_router": 0,
    }
