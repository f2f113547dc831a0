"""The simulated robot's sweep about a pose, the EGM stream of its own motion, the amplitude that
carries the sphere across the laser plane, and the refusals (limits, joints, a driver that cannot
sweep, an EGM target for a controller)."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from libcal import MeasurementVolume, forward_kinematics
from libcal.planning import physical_poses
from libcal.simulation import paper_cell
from schemas.motion import SweepRequest
from services.bus import Refused
from services.robot_adapter.driver import Reading, SimulatedRobot
from services.robot_adapter.egm import EgmReceiver
from services.robot_adapter.egm.receiver import stream_arrays
from services.robot_adapter.egm.sender import EgmSender
from services.robot_adapter.handlers import sweep
from services.robot_adapter.settings import RobotAdapterSettings
from services.scanner_adapter.profiles import sweep_amplitude

Q_REF = np.array([0.1, 0.4, 0.2, 0.0, 0.5, 0.3])
DQ = np.array([0.02, -0.01, 0.0, 0.0, 0.03, 0.0])


def _robot() -> SimulatedRobot:
    true, nominal = paper_cell()
    robot = SimulatedRobot(true, nominal, np.random.default_rng(0), time_scale=0.0, repeatability=0.0)
    robot.move(Q_REF, None)
    return robot


def test_readings_follow_the_sweep_and_come_back() -> None:
    robot = _robot()
    seen: list[tuple[float, float, np.ndarray, bool]] = []
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            before = time.time()
            r = robot.read()
            seen.append((before, time.time(), r.q, r.moving))
            time.sleep(0.01)

    watcher = threading.Thread(target=watch)
    watcher.start()
    time.sleep(0.05)
    started = robot.sweep(DQ, 0.6)
    done.set()
    watcher.join()
    during = [(t0, t1, q) for t0, t1, q, moving in seen if moving]
    assert len(during) > 30
    for t0, t1, q in during:
        # the reading is of an instant between t0 and t1: within the motion of half that time
        expected = Q_REF + np.sin(2 * np.pi * ((t0 + t1) / 2 - started) / 0.6) * DQ
        assert np.max(np.abs(q - expected)) <= 2 * np.pi / 0.6 * 0.03 * (t1 - t0) / 2 + 1e-9
    assert max(np.max(np.abs(q - Q_REF)) for _, _, q in during) > 0.9 * 0.03  # it did swing
    after = robot.read()
    assert not after.moving and np.array_equal(after.q, Q_REF)


def test_a_sweep_past_the_limits_or_of_the_wrong_size_is_refused() -> None:
    robot = _robot()
    limits = robot.joint_limits
    dq = np.zeros(6)
    dq[1] = limits[1, 1] - Q_REF[1] + 0.01
    with pytest.raises(Refused, match=r"q: joint 2 target .* is outside its limits"):
        robot.sweep(dq, 0.5)
    with pytest.raises(Refused, match="dq: the robot has 6 joints, got 3 amplitudes"):
        robot.sweep(np.zeros(3), 0.5)
    assert np.array_equal(robot.read().q, Q_REF)  # refused: it did not move


def test_a_driver_that_cannot_sweep_is_named() -> None:
    class MoveOnly:
        joint_limits = np.array([[-1.0, 1.0]] * 6)

        def read(self) -> Reading:
            return Reading(np.zeros(6), np.eye(4), False)

        def move(self, q: np.ndarray, speed: float | None) -> float:
            return 0.0

    with pytest.raises(Refused, match="robot/sweep: the MoveOnly driver cannot sweep about a pose"):
        sweep(MoveOnly(), SweepRequest(request_id="s", dq=(0.0,) * 6, duration_s=1.0))


def test_the_egm_stream_is_the_robots_motion() -> None:
    robot = _robot()
    nominal = paper_cell()[1]
    with EgmReceiver(max_delay=0.5) as rx:
        with EgmSender(("127.0.0.1", rx.port), robot.read, rate=250.0, clock_offset=7.0):
            rx.latest(timeout=2.0)
            begin = time.monotonic()
            started = robot.sweep(DQ, 0.8)
            end = time.monotonic()
            time.sleep(0.1)
        samples = rx.window(begin, end)
    times, q, poses = stream_arrays(samples)
    assert len(times) > 0.8 * 250 * 0.7  # most of the 250 Hz stream
    expected = Q_REF + np.sin(2 * np.pi * np.clip(times - 7.0 - started, 0, 0.8) / 0.8)[:, None] * DQ
    assert np.max(np.abs(q - expected)) < 2 * np.pi / 0.8 * 0.03 * 0.004  # stamped at reading, ±4 ms
    np.testing.assert_allclose(poses, forward_kinematics(nominal.robot, q), atol=1e-3)


def test_the_amplitude_carries_the_sphere_across_the_laser_plane() -> None:
    _, nominal = paper_cell()

    def centre(q: np.ndarray) -> np.ndarray:
        T = nominal.T_S_B @ forward_kinematics(nominal.robot, q[None])[0]
        return T[:3, :3] @ nominal.c_E + T[:3, 3]

    for q in physical_poses(nominal, MeasurementVolume(), 5, np.random.default_rng(3)):
        c0 = centre(q)
        dq = sweep_amplitude(nominal, q, reach=40.0)
        travel = abs(c0[1]) + 40.0
        for sign in (1.0, -1.0):
            c = centre(q + sign * dq)
            # first order in a travel of ~100 mm: within a few mm of the line along y_S
            assert abs(c[1] - c0[1] - sign * travel) < 0.05 * travel
            assert np.linalg.norm((c - c0)[[0, 2]]) < 0.05 * travel
        ends = sorted(centre(q + s * dq)[1] for s in (1.0, -1.0))
        assert ends[0] < -35.0 and ends[1] > 35.0  # the sphere (R 30 mm) crosses y_S = 0 whole


def test_an_egm_target_is_for_the_simulated_robot_only(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GRINDCELL_ROBOT_URL", "abb-rws1://127.0.0.1:8080")
    monkeypatch.setenv("GRINDCELL_ROBOT_EGM_TARGET", "127.0.0.1:6510")
    with pytest.raises(ValueError, match="robot_egm_target: only the simulated robot streams EGM"):
        RobotAdapterSettings()
    monkeypatch.setenv("GRINDCELL_ROBOT_URL", "simulated")
    monkeypatch.setenv("GRINDCELL_ROBOT_EGM_TARGET", "nowhere")
    with pytest.raises(ValueError, match="robot_egm_target"):
        RobotAdapterSettings()
