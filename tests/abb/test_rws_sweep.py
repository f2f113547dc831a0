"""The RWS driver's sweep about a pose against the emulated controllers on the wire: the readings
over RWS and the controller's own EGM stream follow the emulator's motion (a sine, fitted here
from the EGM stream alone), ``robot/sweep`` serves the RWS driver, and each refusal — manual mode,
motors off, RAPID stopped, mastership, limits, the module's own bounds, a sweep under way — is
clear and leaves the robot where it was. ``GcServer``'s sweep itself runs only on a controller."""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from libcal.kinematics import forward_kinematics
from schemas.motion import SweepRequest
from services.bus import Refused
from services.cell.rws_emulator import RwsEmulator
from services.robot_adapter.abb.rws import RwsRobot
from services.robot_adapter.abb.rws_client import ControllerError
from services.robot_adapter.abb.rws_connect import connect_rws
from services.robot_adapter.egm import EgmReceiver
from services.robot_adapter.egm.receiver import stream_arrays
from services.robot_adapter.handlers import sweep
from services.robot_adapter.settings import RobotAdapterSettings

# The EGM stream checked against the sweep within 50 ms of host time.
pytestmark = pytest.mark.serial

ENV = {"GRINDCELL_ROBOT_TIME_SCALE": "0", "GRINDCELL_ROBOT_SEED": "7"}
Q_REF = np.array([0.1, 0.4, 0.2, 0.0, 0.5, 0.3])
DQ = np.array([0.02, -0.01, 0.0, 0.0, 0.03, 0.0])
CLOCK = 3.0  # the controller's clock minus this host's, s
SWEEP_S = 0.8


@pytest.fixture(scope="module")
def egm() -> Iterator[EgmReceiver]:
    with EgmReceiver(max_delay=0.5) as rx:
        yield rx


@pytest.fixture(scope="module", params=["rws1", "rws2"])
def emulator(request: pytest.FixtureRequest, egm: EgmReceiver) -> Iterator[RwsEmulator]:
    with RwsEmulator(request.param, ENV, egm=f"127.0.0.1:{egm.port}", egm_clock_offset=CLOCK) as emu:
        yield emu


def _driver(emu: RwsEmulator, limits: np.ndarray | None = None) -> RwsRobot:
    nominal = RobotAdapterSettings().nominal().robot
    return connect_rws(
        emu.url,
        nominal.joint_limits if limits is None else limits,
        user="Default User",
        password="robotics",
        ca=emu.ca,
        insecure=False,
        timeout_s=1.0,
        move_timeout_s=10.0,
        simulation_truth=False,
    )


@pytest.fixture
def robot(emulator: RwsEmulator) -> Iterator[RwsRobot]:
    driver = _driver(emulator)
    driver.move(Q_REF, None)
    yield driver
    driver.close()


def _sine(times: np.ndarray, start: float) -> np.ndarray:
    """The motion the test expects of the emulated controller: Q_REF + sin(2π(t − start)/T)·DQ
    within the sweep, Q_REF outside it."""
    phase = np.clip(times - start, 0.0, SWEEP_S) / SWEEP_S
    return Q_REF + np.sin(2.0 * np.pi * phase)[:, None] * DQ


def _fit_start(times: np.ndarray, q: np.ndarray, around: float) -> tuple[float, float]:
    """The start (s) of the sine that best explains the stream, searched 0.1 ms apart within
    −20 … +300 ms of ``around``, and its largest joint error, rad."""
    grid = around + np.arange(-0.02, 0.3, 1e-4)
    errors = [float(np.max(np.abs(q - _sine(times, t0)))) for t0 in grid]
    best = int(np.argmin(errors))
    return float(grid[best]), errors[best]


def test_readings_and_the_controllers_egm_follow_the_sweep(egm: EgmReceiver, robot: RwsRobot) -> None:
    seen: list[tuple[float, float, np.ndarray, bool]] = []
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            before = time.time()
            r = robot.read()
            seen.append((before, time.time(), r.q, r.moving))

    egm.latest(timeout=5.0)
    watcher = threading.Thread(target=watch)
    watcher.start()
    begin = time.monotonic()
    sent = robot.sweep(DQ, SWEEP_S)
    end = time.monotonic()
    done.set()
    watcher.join()
    time.sleep(0.1)
    times, q, poses = stream_arrays(egm.window(begin, end))
    assert len(times) > SWEEP_S * 250 * 0.7  # most of the 250 Hz stream
    # the controller's stream is the sine, on the controller's clock, started just after the request
    start, worst = _fit_start(times - CLOCK, q, sent)
    # not before the request; after it by what the emulator process takes to be scheduled (96 ms
    # seen with the machine busy)
    assert sent - 0.005 <= start <= sent + 0.25
    speed = 2 * np.pi / SWEEP_S * np.abs(DQ).max()  # the fastest joint's top speed, rad/s
    assert worst < speed * 0.004  # stamped at reading, within a few ms
    assert np.max(np.abs(q - Q_REF)) > 0.95 * np.abs(DQ).max()  # it did swing all the way
    np.testing.assert_allclose(
        poses, forward_kinematics(RobotAdapterSettings().nominal().robot, q), atol=1e-3
    )
    # the readings over RWS are of an instant within their request: the motion of half that time
    during = [(t0, t1, qq) for t0, t1, qq, moving in seen if moving]
    assert len(during) > 5
    for t0, t1, qq in during:
        expected = _sine(np.array([(t0 + t1) / 2]), start)[0]
        assert np.max(np.abs(qq - expected)) <= speed * ((t1 - t0) / 2 + 0.002)
    assert max(np.max(np.abs(qq - Q_REF)) for _, _, qq in during) > 0.3 * np.abs(DQ).max()
    after = robot.read()
    assert not after.moving
    np.testing.assert_allclose(after.q, Q_REF, rtol=0, atol=1e-13)


def test_robot_sweep_serves_the_rws_driver(robot: RwsRobot) -> None:
    before = time.time()
    reply = sweep(robot, SweepRequest(request_id="s1", dq=tuple(DQ), duration_s=0.3))
    after = time.time()
    assert before <= reply.started.timestamp() <= after - 0.3  # the reply comes when back
    assert reply.duration_s == 0.3 and not reply.state.moving
    np.testing.assert_allclose(reply.state.q, Q_REF, rtol=0, atol=1e-13)


@pytest.mark.parametrize(
    ("switch", "undo", "expected"),
    [
        ("manual", "auto", "manual mode (MANR)"),
        ("motors-off", "motors-on", "the motors are off (controller state motoroff)"),
        ("rapid-stopped", "rapid-running", "RAPID is stopped"),
        ("mastership-held", "mastership-free", "another client holds the mastership (local)"),
    ],
)
def test_a_controller_not_ready_refuses_the_sweep_within_2s(
    emulator: RwsEmulator, robot: RwsRobot, switch: str, undo: str, expected: str
) -> None:
    emulator.switch(switch)
    try:
        start = time.monotonic()
        with pytest.raises(ControllerError, match=re.escape(expected)):
            robot.sweep(DQ, 0.3)
        assert time.monotonic() - start < 2.0
        np.testing.assert_allclose(robot.read().q, Q_REF, rtol=0, atol=1e-13)
    finally:
        emulator.switch(undo)
    assert robot.sweep(DQ, 0.2) > 0  # the next sweep works


def test_bad_sweeps_are_refused_before_sending(robot: RwsRobot) -> None:
    limits = robot.joint_limits
    dq = np.zeros(6)
    dq[1] = limits[1, 1] - Q_REF[1] + 0.01
    with pytest.raises(Refused, match=r"q: joint 2 target .* is outside its limits"):
        robot.sweep(dq, 0.3)
    dq = np.zeros(6)
    dq[4] = Q_REF[4] - limits[4, 0] + 0.01  # the backward end leaves the lower limit
    with pytest.raises(Refused, match=r"q: joint 5 target .* is outside its limits"):
        robot.sweep(dq, 0.3)
    with pytest.raises(Refused, match="dq: the robot has 6 joints, got 3 amplitudes"):
        robot.sweep(np.zeros(3), 0.3)
    with pytest.raises(Refused, match=r"duration_s: a sweep takes a positive time, got 0\.0"):
        robot.sweep(DQ, 0.0)
    after = robot.read()
    assert not after.moving
    np.testing.assert_allclose(after.q, Q_REF, rtol=0, atol=1e-13)


def test_a_sweep_the_module_refuses_reports_its_event_log(emulator: RwsEmulator) -> None:
    nominal = RobotAdapterSettings().nominal().robot
    wide = nominal.joint_limits + np.array([-1.0, 1.0])  # the driver lets it through; the module does not
    driver = _driver(emulator, limits=wide)
    driver.move(Q_REF, None)
    dq = np.zeros(6)
    dq[0] = nominal.joint_limits[0, 1] - Q_REF[0] + 0.2
    with pytest.raises(
        ControllerError,
        match=r"did not make sweep \d+: event 80002: grindcell sweep outside joint bounds: .*axis 1 ",
    ):
        driver.sweep(dq, 0.3)
    np.testing.assert_allclose(driver.read().q, Q_REF, rtol=0, atol=1e-13)
    driver.close()


def test_a_second_sweep_while_sweeping_is_refused(robot: RwsRobot) -> None:
    worker = threading.Thread(target=robot.sweep, args=(DQ, 0.6))
    worker.start()
    try:
        deadline = time.monotonic() + 2.0
        while not robot.read().moving and time.monotonic() < deadline:
            time.sleep(0.01)
        with pytest.raises(Refused, match="the robot is already moving"):
            robot.sweep(DQ, 0.3)
    finally:
        worker.join()
    np.testing.assert_allclose(robot.read().q, Q_REF, rtol=0, atol=1e-13)
