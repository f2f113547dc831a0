"""The EGM receiver against the emulated controller, a real process on loopback: the rate, the
stamps and units, and the faults (lost packets, late packets, silence) as clear errors."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from libcal import forward_kinematics, load_robot
from services.robot_adapter.egm import EgmReceiver, EgmStreamError

# Lost and late packets told apart by sub-second arrival times.
pytestmark = pytest.mark.serial

Q_REF = [0.1, 0.3, -0.2, 0.4, 0.5, -0.6]
DQ = [0.05, 0.0, 0.0, 0.0, 0.0, 0.1]


@contextmanager
def emulator(port: int, *args: str) -> Iterator[subprocess.Popen[bytes]]:
    cmd = [sys.executable, "-m", "emulators.abb_egm", "--port", str(port), "--q", *map(str, Q_REF)]
    cmd += ["--dq", *map(str, DQ), "--epoch", "0", *args]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE)
    try:
        yield proc
    finally:
        proc.terminate()
        proc.wait(5)


def _motion(t: np.ndarray) -> np.ndarray:
    """The emulator's joint motion, written here from its documented formula (epoch 0, period 2 s)."""
    return np.asarray(Q_REF) + np.sin(2 * np.pi * t / 2.0)[:, None] * np.asarray(DQ)


def test_stream_rate_stamps_and_units() -> None:
    offset = 1234.5
    with EgmReceiver(max_delay=0.5) as rx, emulator(rx.port, "--clock-offset", str(offset)):
        rx.latest(timeout=15.0)  # the process is up
        start = time.monotonic()
        time.sleep(1.0)
        got = rx.window(start, time.monotonic())
    stamps = np.array([s.stamp for s in got])
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate >= 249.0
    assert np.allclose(np.diff(stamps), 0.004, atol=2e-6)
    assert [s.seqno for s in got] == list(range(got[0].seqno, got[0].seqno + len(got)))
    # The controller's clock runs `offset` ahead of this host's wall clock.
    wall = stamps - offset
    assert abs(np.median(time.time() - wall) - 1.0) < 1.0
    q = np.array([s.q for s in got])
    assert np.allclose(q, _motion(wall), atol=1e-9)  # degrees on the wire, rad here
    robot = load_robot("abb-irb6650s")
    T = np.array([s.T_B_E for s in got])
    assert np.allclose(T, forward_kinematics(robot, q), atol=1e-6)  # mm, quaternion → matrix


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--loss", "0.05"), "lost between"),
        (("--late-every", "50", "--late-by", "0.7"), "late"),
    ],
)
def test_lost_or_late_packets_fail_the_window_and_the_next_works(args: tuple[str, ...], message: str) -> None:
    with EgmReceiver(max_delay=0.5) as rx:
        with emulator(rx.port, *args):
            rx.latest(timeout=15.0)
            start = time.monotonic()
            time.sleep(2.0)  # the first late packets (0.7 s late) are in
            t0 = time.monotonic()
            with pytest.raises(EgmStreamError, match=message):
                rx.window(start, time.monotonic())
            assert time.monotonic() - t0 < 2.0
        restarted = time.monotonic()
        with emulator(rx.port):  # a clean stream again: the next window works
            while rx.latest(timeout=15.0).received <= restarted:
                time.sleep(0.01)
            start = time.monotonic()
            # the window once the receiver has read past its end: a loaded machine may run the
            # reading thread late, which is not what this test is about
            while rx.latest(timeout=15.0).received <= start + 0.5:
                time.sleep(0.01)
            assert len(rx.window(start, start + 0.5)) > 50  # clean: no error raised


def test_silent_controller_is_named_within_the_timeout() -> None:
    with EgmReceiver() as rx:
        t0 = time.monotonic()
        with pytest.raises(EgmStreamError, match=f"no feedback on UDP port {rx.port} for 1.0 s"):
            rx.latest(timeout=1.0)
        assert time.monotonic() - t0 < 2.0


def test_garbage_datagram_is_an_error_in_its_window() -> None:
    import socket

    with EgmReceiver() as rx:
        start = time.monotonic()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(b"\xff\xff\xff", ("127.0.0.1", rx.port))
        time.sleep(0.3)
        with pytest.raises(EgmStreamError, match="not an EgmRobot message"):
            rx.window(start, time.monotonic())
