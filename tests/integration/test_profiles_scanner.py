"""The scanner adapter in profiles mode as a process on the bus (`cell up --scanner
profiles://…`), the emulated controller streaming EGM to it: a scan request returns the sphere
assembled at the robot's pose with the latency estimated from the sweep; lost EGM packets refuse
the scan clearly within 2 s of the sweep, and the next scan works."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from conftest import Cell
from tests_integration_support import CELL, free_base_port, joint_targets

from libcal import forward_kinematics
from libcal.fitting import fit_sphere
from libcal.simulation import paper_cell
from schemas.motion import MoveReply, MoveRequest
from schemas.scan import ScanReply, ScanRequest
from schemas.topics import Topics
from services.bus import BusSettings, RemoteError, bus_session, request
from services.cell.launcher import Launcher, endpoints
from services.cell.ports import free_port
from services.cell.scanner_url import scanner_env

PERIOD = 2.0
ROBOT_CLOCK, SCANNER_CLOCK = 5.0, 5.0 - 0.0121  # τ = 12.1 ms


def _on_the_plane() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A pose of the paper's cell (true robot) with the sphere centre on the laser plane y_S = 0,
    the joint swing carrying it ±40 mm across, and the centre there (Newton on a numerical Jacobian)."""
    true, _ = paper_cell()

    def centre(q: np.ndarray) -> np.ndarray:
        T = true.T_S_B @ forward_kinematics(true.robot, q[None])[0]
        return T[:3, :3] @ true.c_E + T[:3, 3]

    def jac(q: np.ndarray) -> np.ndarray:
        return np.column_stack([(centre(q + 1e-6 * e) - centre(q - 1e-6 * e)) / 2e-6 for e in np.eye(6)])

    q = np.array(joint_targets(1, 5)[0])
    for _ in range(5):
        q = q - np.linalg.pinv(jac(q)[1:2]) @ centre(q)[1:2]
    dq = np.linalg.lstsq(jac(q), np.array([0.0, 40.0, 0.0]), rcond=None)[0]
    return q, dq, centre(q)


@pytest.fixture
def profiles_cell(tmp_path: Path) -> Iterator[tuple[Cell, int, np.ndarray, np.ndarray, float]]:
    q, dq, _ = _on_the_plane()
    epoch = time.time()
    egm_port = free_port()  # a TCP pick; UDP on the same number is free as well in practice
    base = free_base_port()
    env = {
        "GRINDCELL_LEASE_MS": "1000",
        "GRINDCELL_ROBOT_TIME_SCALE": "0.05",
        "GRINDCELL_REQUEST_TIMEOUT_S": "10",
        **scanner_env(f"profiles://127.0.0.1:{egm_port}?sweep_s=2.5&max_delay_ms=500"),
        "GRINDCELL_SCANNER_PROFILER_SWING": json.dumps([q.tolist(), dq.tolist(), PERIOD, epoch]),
        "GRINDCELL_SCANNER_PROFILER_CLOCK_OFFSET_S": str(SCANNER_CLOCK),
    }
    services = ("robot_adapter", "scanner_adapter")
    launcher = Launcher(
        CELL, base, services, extra_env=env, max_restarts=0, log_dir=tmp_path / "logs", secure=False
    )
    launcher.start()
    settings = BusSettings(cell_id=CELL, connect=tuple(endpoints(base, services)), lease_ms=1000)
    try:
        with bus_session(settings) as session:
            c = Cell(launcher, session, Topics(CELL), tmp_path / "runs", tmp_path / "store", base)
            c.wait_alive(services)
            yield c, egm_port, q, dq, epoch
    finally:
        launcher.stop()


def _controller(
    port: int, q: np.ndarray, dq: np.ndarray, epoch: float, *args: str
) -> subprocess.Popen[bytes]:
    cmd = [sys.executable, "-m", "emulators.abb_egm", "--port", str(port), "--q", *map(str, q)]
    cmd += ["--dq", *map(str, dq), "--period", str(PERIOD), "--epoch", str(epoch)]
    return subprocess.Popen([*cmd, "--clock-offset", str(ROBOT_CLOCK), *args])


def _scan(cell: Cell, rid: str) -> ScanReply:
    return request(cell.session, cell.topics.scanner_scan, ScanRequest(request_id=rid), (ScanReply,), 60.0)


def test_profile_scans_on_the_bus(profiles_cell: tuple[Cell, int, np.ndarray, np.ndarray, float]) -> None:
    cell, port, q, dq, epoch = profiles_cell
    _, _, centre = _on_the_plane()
    request(cell.session, cell.topics.robot_move, MoveRequest(request_id="m", q=tuple(q)), (MoveReply,), 30.0)
    lossy = _controller(port, q, dq, epoch, "--loss", "0.02")
    try:
        time.sleep(3.0)  # the process is up and streaming
        t0 = time.monotonic()
        with pytest.raises(RemoteError, match=r"the sweep's pose stream is broken: EGM: packet \d+ lost"):
            _scan(cell, "lossy")
        assert time.monotonic() - t0 < 2.5 + 0.2 + 0.5 + 2.0  # the sweep, its margins, the delay; then 2 s
    finally:
        lossy.terminate()
        lossy.wait(5)
    clean = _controller(port, q, dq, epoch)
    try:
        time.sleep(3.0)
        reply = _scan(cell, "clean")
    finally:
        clean.terminate()
        clean.wait(5)
    assert reply.message.source.startswith("profiles: latency 12.")
    points = reply.arrays["points"].astype(np.float64)
    fit = fit_sphere(points, np.random.default_rng(0))
    assert fit.accepted
    # The stream reports the nominal robot, the profiler sees the true one: their motions differ
    # by the DH errors over ±40 mm, a few µm.
    assert np.linalg.norm(fit.centre - centre) < 0.05
