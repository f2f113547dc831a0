"""A line-profile scan on the loopback wire: the emulated controller streams EGM while its robot
swings the sphere through the laser plane; the simulated profiler stamps on its own clock. The
scanner adapter estimates the latency from the sweep and assembles the sphere at the reference
pose; a broken stream fails the scan clearly, and the next one works."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from libcal import CellModel, forward_kinematics, load_robot
from libcal.fitting import fit_sphere
from libcal.frames import invert, make_transform, rot_x
from services.bus import Refused
from services.robot_adapter.egm import EgmReceiver
from services.scanner_adapter.profiles import ProfileScanner, SimulatedProfiler

ROBOT = load_robot("abb-irb6650s")
Q_REF = np.array([0.2, 0.5, 0.1, 0.3, -0.8, 0.4])
C_E = np.array([-35.0, 17.0, 360.0])
CENTRE_S = np.array([5.0, 0.0, 250.0])
PERIOD = 2.0
ROBOT_CLOCK, SCANNER_CLOCK = 3.0, 3.0 - 0.0173  # τ = t_robot − t_scanner = 17.3 ms


def _cell() -> tuple[CellModel, np.ndarray]:
    """A cell whose scanner sees the sphere on its laser plane at Q_REF, and the joint swing
    that carries the sphere ±40 mm across the plane (least squares on a finite-difference Jacobian)."""
    T_B_E = forward_kinematics(ROBOT, Q_REF[None])[0]
    R = rot_x(np.pi)
    T_S_B = make_transform(R, CENTRE_S - R @ C_E) @ invert(T_B_E)
    cell = CellModel(robot=ROBOT, T_S_B=T_S_B, c_E=C_E)

    def centre(q: np.ndarray) -> np.ndarray:
        T = T_S_B @ forward_kinematics(ROBOT, q[None])[0]
        return T[:3, :3] @ C_E + T[:3, 3]

    h = 1e-6
    J = np.column_stack([(centre(Q_REF + h * e) - centre(Q_REF - h * e)) / (2 * h) for e in np.eye(6)])
    return cell, np.linalg.lstsq(J, np.array([0.0, 40.0, 0.0]), rcond=None)[0]


@contextmanager
def controller(port: int, dq: np.ndarray, epoch: float, *args: str) -> Iterator[None]:
    cmd = [sys.executable, "-m", "emulators.abb_egm", "--port", str(port), "--q", *map(str, Q_REF)]
    cmd += ["--dq", *map(str, dq), "--period", str(PERIOD), "--epoch", str(epoch)]
    cmd += ["--clock-offset", str(ROBOT_CLOCK), *args]
    proc = subprocess.Popen(cmd)
    try:
        yield
    finally:
        proc.terminate()
        proc.wait(5)


def test_profile_scan_estimates_the_latency_and_places_the_sphere() -> None:
    cell, dq = _cell()
    epoch = time.time()
    rng = np.random.default_rng(7)
    profiler = SimulatedProfiler(ROBOT, cell, Q_REF, dq, PERIOD, epoch, SCANNER_CLOCK, rng)
    T_B_E_ref = forward_kinematics(ROBOT, Q_REF[None])[0]
    with EgmReceiver(max_delay=0.5) as rx, controller(rx.port, dq, epoch):
        rx.latest(timeout=15.0)
        scanner = ProfileScanner(rx, profiler, cell.T_S_B, rng, sweep_s=2.5)
        scan = scanner.scan(T_B_E_ref)
    assert scan.estimated and abs(scan.latency - 0.0173) < 0.5e-3
    fit = fit_sphere(scan.points.astype(np.float64), rng)
    assert fit.accepted and np.linalg.norm(fit.centre - CENTRE_S) < 0.01
    assert "profiles: latency 17." in scan.source


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (("--loss", "0.02"), r"EGM: packet \d+ lost between"),
        (("--late-every", "50", "--late-by", "1.2"), r"EGM: packet \d+ arrived \d+ ms late"),
    ],
)
def test_lost_or_late_packets_fail_the_scan_clearly_and_the_next_scan_works(
    fault: tuple[str, ...], message: str
) -> None:
    cell, dq = _cell()
    epoch = time.time()
    rng = np.random.default_rng(8)
    profiler = SimulatedProfiler(ROBOT, cell, Q_REF, dq, PERIOD, epoch, SCANNER_CLOCK, rng)
    T_B_E_ref = forward_kinematics(ROBOT, Q_REF[None])[0]
    with EgmReceiver(max_delay=0.5) as rx:
        scanner = ProfileScanner(rx, profiler, cell.T_S_B, rng, sweep_s=2.5, latency=0.0173)
        with controller(rx.port, dq, epoch, *fault):
            rx.latest(timeout=15.0)
            t0 = time.monotonic()
            with pytest.raises(Refused, match="the sweep's pose stream is broken: " + message):
                scanner.scan(T_B_E_ref)
            assert (
                time.monotonic() - t0 < 2.5 + 0.2 + 0.5 + 2.0
            )  # the sweep, its margins, the delay; then 2 s
        restarted = time.monotonic()
        with controller(rx.port, dq, epoch):
            while rx.latest(timeout=15.0).received <= restarted:
                time.sleep(0.01)
            scan = scanner.scan(T_B_E_ref)
    assert not scan.estimated
    assert np.linalg.norm(fit_sphere(scan.points.astype(np.float64), rng).centre - CENTRE_S) < 0.01
