"""A calibration job in profiles mode across the real processes: at every pose the scanner adapter
has the simulated robot sweep about it (``robot/sweep``), the robot adapter streams its own motion
as EGM, the latency is estimated from each sweep, and the calibration lands where the simulated
area scanner's does. Packets lost or late on the way (a UDP relay of the test's own between the
robot and the scanner) fail the job clearly within 2 s, store nothing, and the next job works.

The poses put the sphere centre on the laser plane (a profiles job's poses should: the sweep is
then shortest) and the solver accepts scans whose free-fit diameter is within 0.25 mm: a sphere
assembled on the uncalibrated robot's motion is stretched by its kinematic scale error along the
sweep (±0.16 mm with the paper's Table II errors; 0.000 mm when the profiler's robot is the
nominal one), past the area scanner's 0.1 mm rule."""

from __future__ import annotations

import heapq
import json
import socket
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest
from cell_processes import stored_nothing
from conftest import Cell
from tests_integration_support import CELL, free_base_port, joint_targets

from libcal import CellModel, FloatArray, forward_kinematics
from libcal.fitting import SphereAcceptance
from libcal.identification import calibrate_from_scans
from libcal.noise import repeatability_sigma
from libcal.simulation import paper_cell, scan_area
from schemas.jobs import ProgressEvent, ResultEvent, StartCalibration
from schemas.motion import MoveReply, MoveRequest
from schemas.scan import ScanReply, ScanRequest
from schemas.topics import Topics
from services.bus import BusSettings, bus_session, request
from services.cell.client import JobFollower, submit
from services.cell.launcher import Launcher, endpoints
from services.cell.ports import free_port
from services.cell.scanner_url import scanner_env

# The estimated scanner latency within 5 ms of the emulated one.
pytestmark = pytest.mark.serial

SWEEP_S, MAX_DELAY_S, MARGIN_S = 1.5, 0.5, 0.1
ROBOT_CLOCK, SCANNER_CLOCK = 5.0, 5.0 - 0.0121  # τ = t_robot − t_scanner = 12.1 ms
N_POSES = 14
DIAMETER_TOLERANCE_MM = 0.25


def _on_the_plane(n: int, seed: int) -> tuple[tuple[float, ...], ...]:
    """``n`` calibration poses of the paper's cell moved (Newton on the nominal model's numerical
    Jacobian, least joint motion) until the sphere centre is on the laser plane y_S = 0, each
    0.1 rad inside the joint limits (room for a sweep of a few hundredths)."""
    _, nominal = paper_cell()
    limits = nominal.robot.joint_limits

    def y(q: np.ndarray) -> float:
        T = nominal.T_S_B @ forward_kinematics(nominal.robot, q[None])[0]
        return float((T[:3, :3] @ nominal.c_E + T[:3, 3])[1])

    poses = []
    for q in np.array(joint_targets(n + 6, seed)):
        for _ in range(5):
            g = np.array([(y(q + 1e-6 * e) - y(q - 1e-6 * e)) / 2e-6 for e in np.eye(len(q))])
            q = q - g * y(q) / (g @ g)
        if np.all(q > limits[:, 0] + 0.1) and np.all(q < limits[:, 1] - 0.1):
            poses.append(tuple(float(x) for x in q))
    assert len(poses) >= n
    return tuple(poses[:n])


class Relay:
    """UDP from the robot adapter to the scanner adapter: passes every datagram, or drops every
    ``every``-th (``mode = "lose"``), or holds it back ``late_by`` s (``mode = "late"``)."""

    def __init__(self, target: tuple[str, int], every: int = 50, late_by: float = 1.0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.001)
        self.port = int(self.sock.getsockname()[1])
        self.target, self.every, self.late_by = target, every, late_by
        self.mode = "pass"
        self.seen = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        held: list[tuple[float, int, bytes]] = []
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                data = b""
            if data:
                self.seen += 1
                faulty = self.mode != "pass" and self.seen % self.every == 0
                if faulty and self.mode == "late":
                    heapq.heappush(held, (time.monotonic() + self.late_by, self.seen, data))
                elif not faulty:
                    out.sendto(data, self.target)
            while held and held[0][0] <= time.monotonic():
                out.sendto(heapq.heappop(held)[2], self.target)
        out.close()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()


@pytest.fixture
def profiles_cell(tmp_path: Path) -> Iterator[tuple[Cell, Relay]]:
    egm_port = free_port()  # a TCP pick; UDP on the same number is free as well in practice
    relay = Relay(("127.0.0.1", egm_port))
    base = free_base_port()
    env = {
        "GRINDCELL_LEASE_MS": "1000",
        "GRINDCELL_ROBOT_TIME_SCALE": "0.05",
        "GRINDCELL_REQUEST_TIMEOUT_S": "10",
        "GRINDCELL_ROBOT_EGM_TARGET": f"127.0.0.1:{relay.port}",
        "GRINDCELL_ROBOT_EGM_CLOCK_OFFSET_S": str(ROBOT_CLOCK),
        "GRINDCELL_SOLVER_ARCHIVE_DIR": str(tmp_path / "runs"),
        "GRINDCELL_SOLVER_SCAN_TIMEOUT_S": "30",
        "GRINDCELL_SOLVER_DIAMETER_TOLERANCE_MM": str(DIAMETER_TOLERANCE_MM),
        "GRINDCELL_DATA_DIR": str(tmp_path / "store"),
        **scanner_env(
            f"profiles://127.0.0.1:{egm_port}?sweep_s={SWEEP_S}&max_delay_ms={1e3 * MAX_DELAY_S:.0f}"
        ),
        "GRINDCELL_SCANNER_PROFILER_CLOCK_OFFSET_S": str(SCANNER_CLOCK),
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
            yield c, relay
    finally:
        launcher.stop()
        relay.close()


def _area_reference(q: np.ndarray, seed: int) -> float:
    """The held-out centre error (RMS, mm) of the simulated area scanner's calibration at ``q``:
    the paper's cell scanned in-process (true kinematics, 0.11 mm RP scatter), calibrated from the
    nominal model."""
    return _holdout(_area_calibration(q, seed))


def _area_calibration(q: np.ndarray, seed: int) -> CellModel:
    true, nominal = paper_cell()
    rng = np.random.default_rng(seed)
    T = true.T_S_B @ forward_kinematics(true.robot, q)
    centres = np.einsum("nij,j->ni", T[:, :3, :3], true.c_E) + T[:, :3, 3]
    centres = centres + rng.normal(0.0, repeatability_sigma(0.11), centres.shape)  # the RP scatter
    clouds = []
    for c, t in zip(centres, T[:, :3, 3], strict=True):
        stem = (t - c) / np.linalg.norm(t - c)
        clouds.append(np.asarray(scan_area(c, stem, rng).points, dtype=np.float32))
    return calibrate_from_scans(q, clouds, nominal, np.random.default_rng(seed)).result.model


def _holdout(model: CellModel) -> float:
    """RMS distance (mm) between the centres ``model`` predicts and the true ones at 20 fresh poses."""
    true, _ = paper_cell()
    q = np.array(joint_targets(20, 99))

    def centres(m: CellModel) -> np.ndarray:
        T = m.T_S_B @ forward_kinematics(m.robot, q)
        return np.einsum("nij,j->ni", T[:, :3, :3], m.c_E) + T[:, :3, 3]

    return float(np.sqrt(np.mean(np.sum((centres(model) - centres(true)) ** 2, axis=1))))


def _failing_job(cell: Cell, relay: Relay, mode: str, job_id: str, message: str) -> None:
    follower = JobFollower(cell.session, cell.topics)
    last = [time.monotonic()]

    def seen(event: ProgressEvent) -> None:
        last[0] = time.monotonic()

    relay.mode = mode
    try:
        submit(cell.session, cell.topics, StartCalibration(job_id=job_id, poses=joint_targets(N_POSES, 4)))
        result = follower.wait(job_id, timeout_s=60.0, on_progress=seen)
    finally:
        relay.mode = "pass"
        follower.close()
    assert result.state == "failed"
    assert result.error is not None and "the sweep's pose stream is broken" in result.error, result.error
    assert message in result.error, result.error
    # After the last progress (the move to the pose): the sweep, its margins, the stream's delay;
    # then the error within 2 s.
    assert time.monotonic() - last[0] < SWEEP_S + 2 * MARGIN_S + MAX_DELAY_S + 2.0
    assert stored_nothing(cell.archive / job_id)
    time.sleep(relay.late_by + MAX_DELAY_S)  # packets the fault held back are through: it is over


def compare_with_the_area_scanner(
    result: ResultEvent, poses: Sequence[Sequence[float]], label: str
) -> FloatArray:
    """Re-solve the job's archived dataset (it must reproduce the solver's residual to 1e-9) and
    assert its held-out centre error is within 1.5× + 0.02 mm of an area-scanner calibration at the
    same poses; returns the archived joint readings, (N, 6) rad."""
    assert result.result is not None
    dataset = json.loads(Path(result.dataset or "").read_text())
    folder = Path(result.dataset or "").parent
    q = np.array([o["q"] for o in dataset["observations"]])
    clouds = [np.load(folder / o["cloud"]) for o in dataset["observations"]]
    _, nominal = paper_cell()
    acceptance = SphereAcceptance(diameter_tolerance=DIAMETER_TOLERANCE_MM)
    local = calibrate_from_scans(q, clouds, nominal, np.random.default_rng(5), acceptance=acceptance).result
    assert abs(result.result.residual_rms - local.rms) < 1e-9  # the archive is what was solved
    profiles_err = _holdout(local.model)
    area_err = _area_reference(np.array(poses), 5)
    print(f"{label}, held-out centre RMS: profiles {profiles_err:.4f} mm, area scanner {area_err:.4f} mm")
    print(f"residual RMS: profiles {result.result.residual_rms:.4f} mm")
    assert profiles_err < 1.5 * area_err + 0.02
    return q


def test_profiles_job_calibrates_like_the_area_scanner_and_egm_faults_fail_the_job(
    profiles_cell: tuple[Cell, Relay],
) -> None:
    cell, relay = profiles_cell
    _failing_job(cell, relay, "lose", "lost", "lost between")
    _failing_job(cell, relay, "late", "late", "ms late")

    poses = _on_the_plane(N_POSES, 4)
    follower = JobFollower(cell.session, cell.topics)
    submit(cell.session, cell.topics, StartCalibration(job_id="ok", poses=poses, seed=5))
    result = follower.wait("ok", timeout_s=240.0)
    follower.close()
    assert result.state == "succeeded", result.error
    assert result.result is not None

    compare_with_the_area_scanner(result, poses, "simulated robot")

    # One more sweep: the latency the scanner estimated from it is the clocks' 12.1 ms.
    request(cell.session, cell.topics.robot_move, MoveRequest(request_id="m", q=poses[0]), (MoveReply,), 30.0)
    reply = request(cell.session, cell.topics.scanner_scan, ScanRequest(request_id="s"), (ScanReply,), 60.0)
    assert reply.message.source.startswith("profiles: latency 12."), reply.message.source
