"""The RWS driver against the emulated controllers on the wire: readings and moves equal to the
simulated robot's, and each fault a clear error within 2 s after which the next move works."""

from __future__ import annotations

import math
import re
import time
from collections.abc import Iterator

import numpy as np
import pytest

from libcal.kinematics import forward_kinematics
from services.bus import Refused
from services.cell.rws_emulator import RwsEmulator
from services.cell.simulated import simulated_cell
from services.robot_adapter.abb.rws import RwsRobot, jointtarget_value
from services.robot_adapter.abb.rws_client import ControllerError
from services.robot_adapter.abb.rws_connect import connect_rws, parse_robot_url
from services.robot_adapter.abb.rws_units import degrees_text, radians_from_text
from services.robot_adapter.driver import SimulatedRobot
from services.robot_adapter.settings import RobotAdapterSettings

ENV = {"GRINDCELL_ROBOT_TIME_SCALE": "0", "GRINDCELL_ROBOT_SEED": "7"}


@pytest.fixture(scope="module", params=["rws1", "rws2"])
def emulator(request: pytest.FixtureRequest) -> Iterator[RwsEmulator]:
    with RwsEmulator(request.param, ENV) as emu:
        yield emu


def _driver(emu: RwsEmulator, password: str = "robotics", limits: np.ndarray | None = None) -> RwsRobot:
    nominal = RobotAdapterSettings().nominal().robot
    return connect_rws(
        emu.url,
        nominal.joint_limits if limits is None else limits,
        user="Default User",
        password=password,
        ca=emu.ca,
        insecure=False,
        timeout_s=1.0,
        move_timeout_s=10.0,
        simulation_truth=True,
    )


def _reference() -> SimulatedRobot:
    true, nominal = simulated_cell(RobotAdapterSettings())
    return SimulatedRobot(true, nominal, np.random.default_rng(7), time_scale=0.0)


def _targets(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.uniform(-0.4, 0.4, (n, 6)) + np.array([0.0, 0.3, 0.2, 0.0, 0.5, 0.0])


@pytest.fixture
def robot(emulator: RwsEmulator) -> Iterator[RwsRobot]:
    driver = _driver(emulator)
    yield driver
    driver.close()


def test_moves_and_readings_equal_the_simulated_robot(emulator: RwsEmulator, robot: RwsRobot) -> None:
    # A fresh emulator per dialect: its scatter sequence is the reference's from the first move.
    reference = _reference()
    for q in _targets(3):
        robot.move(q, None)
        reference.move(q, None)
        got, want = robot.read(), reference.read()
        np.testing.assert_array_equal(got.q, want.q)  # bit for bit: degrees on the wire, losslessly
        np.testing.assert_allclose(got.T_B_E, want.T_B_E, rtol=0, atol=1e-9)
        assert got.simulated_T_B_E is not None and want.simulated_T_B_E is not None
        np.testing.assert_array_equal(got.simulated_T_B_E, want.simulated_T_B_E)
        # the flange pose is the nominal FK at the readings, independently of the emulator
        fk = forward_kinematics(RobotAdapterSettings().nominal().robot, got.q[None])[0]
        np.testing.assert_allclose(got.T_B_E, fk, rtol=0, atol=1e-9)


def test_status_of_a_ready_controller(robot: RwsRobot) -> None:
    status = robot.status()
    assert (status.opmode, status.ctrlstate, status.execution, status.mastership) == (
        "AUTO",
        "motoron",
        "running",
        "nomaster",
    )
    assert status.problems() == []


@pytest.mark.parametrize(
    ("switch", "undo", "expected"),
    [
        ("manual", "auto", "manual mode (MANR)"),
        ("motors-off", "motors-on", "the motors are off (controller state motoroff)"),
        ("rapid-stopped", "rapid-running", "RAPID is stopped"),
        ("mastership-held", "mastership-free", "another client holds the mastership (local)"),
        ("drop", "reconnect", "connection failed"),
        ("auth-fail", "auth-ok", "refused the credentials of RWS user 'Default User'"),
    ],
)
def test_fault_is_a_clear_error_within_2s_and_the_next_move_works(
    emulator: RwsEmulator, robot: RwsRobot, switch: str, undo: str, expected: str
) -> None:
    q = _targets(1)[0]
    emulator.switch(switch)
    try:
        start = time.monotonic()
        with pytest.raises(ControllerError, match=re.escape(expected)):
            robot.move(q, None)
        assert time.monotonic() - start < 2.0
    finally:
        emulator.switch(undo)
    robot.move(q, None)
    np.testing.assert_allclose(robot.read().q, q, rtol=0, atol=1e-13)


def test_wrong_password_is_refused(emulator: RwsEmulator) -> None:
    driver = _driver(emulator, password="not-the-password")
    with pytest.raises(ControllerError, match="refused the credentials"):
        driver.read()


def test_a_target_the_controller_refuses_reports_its_event_log(emulator: RwsEmulator) -> None:
    nominal = RobotAdapterSettings().nominal().robot
    wide = nominal.joint_limits + np.array([-1.0, 1.0])  # the driver lets it through; the module does not
    driver = _driver(emulator, limits=wide)
    q = np.zeros(6)
    q[0] = nominal.joint_limits[0, 1] + 0.5
    with pytest.raises(
        ControllerError, match=r"event 80002: grindcell target outside joint bounds: .*axis 1 "
    ):
        driver.move(q, None)
    driver.close()


def test_targets_outside_the_limits_are_refused_before_sending(robot: RwsRobot) -> None:
    q = np.zeros(6)
    q[2] = 10.0
    with pytest.raises(Refused, match=r"joint 3 target 10\.0000 rad is outside its limits"):
        robot.move(q, None)


def test_jointtarget_literal_in_degrees_losslessly() -> None:
    q = np.array([np.pi / 2, -np.pi / 4, 0.1, 0.0, 1e-7, -3.0])
    literal = jointtarget_value(q)
    assert literal.startswith("[[89.9999999999999964916453507326,-44.9999999999999982458226753663,")
    assert literal.endswith("],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]]")
    axes = literal[2:].split("]")[0].split(",")
    np.testing.assert_allclose(np.deg2rad([float(v) for v in axes]), q, rtol=1e-15, atol=0)


def test_degrees_round_trip_is_the_identity_where_float_arithmetic_is_not() -> None:
    rng = np.random.default_rng(0)
    q = np.concatenate([rng.uniform(-7.0, 7.0, 20000), [0.0, np.pi, -np.pi, 1e-300, 5e-324]])
    assert all(radians_from_text(degrees_text(x)) == x for x in q)
    assert sum(np.deg2rad(np.rad2deg(x)) != x for x in q) > 1000  # what a float64 round trip does
    # the text is the angle in degrees, checked against the definition with Python's own π
    assert float(degrees_text(1.0)) == pytest.approx(180.0 / math.pi, rel=1e-15)
    with pytest.raises(ValueError, match="not a finite number of degrees"):
        radians_from_text("nan")
    with pytest.raises(ValueError, match="'12,5' is not a number of degrees"):
        radians_from_text("12,5")


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("http://10.0.0.1", "the scheme must be abb-rws1:// or abb-rws2://"),
        ("abb-rws1://", "no host"),
        ("abb-rws2://10.0.0.1:99999", "the port is not a number"),
        ("abb-rws1://10.0.0.1/rw", "expected only HOST:PORT"),
    ],
)
def test_bad_robot_url(url: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_robot_url(url)


def test_default_ports_and_rws2_needs_a_certificate(monkeypatch: pytest.MonkeyPatch) -> None:
    assert parse_robot_url("abb-rws1://robot").port == 80
    assert parse_robot_url("abb-rws2://robot").port == 443
    monkeypatch.setenv("GRINDCELL_ROBOT_URL", "abb-rws2://robot")
    with pytest.raises(ValueError, match="GRINDCELL_ROBOT_RWS_CA"):
        RobotAdapterSettings()


def test_the_wrong_rws_version_is_a_clear_error(emulator: RwsEmulator) -> None:
    other = "abb-rws2" if emulator.version == "rws1" else "abb-rws1"
    url = other + emulator.url[len("abb-rwsN") :]
    nominal = RobotAdapterSettings().nominal().robot
    driver = connect_rws(
        url,
        nominal.joint_limits,
        user="Default User",
        password="robotics",
        ca=None,
        insecure=True,
        timeout_s=1.0,
        move_timeout_s=10.0,
        simulation_truth=False,
    )
    start = time.monotonic()
    with pytest.raises(ControllerError, match=r"at https?://127\.0\.0\.1:\d+: connection failed on GET"):
        driver.read()
    assert time.monotonic() - start < 2.0
    driver.close()
