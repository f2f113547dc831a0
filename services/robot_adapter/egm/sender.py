"""Stream a driver's readings as a controller's EGM feedback (``EgmRobot`` over UDP).

A real IRC5/OmniCore streams EGM itself; the simulated robot has no controller, so the robot
adapter streams its readings the same way: every ``1/rate`` s one :func:`~services.robot_adapter.
egm.receiver.encode` datagram of :meth:`RobotDriver.read` (joints, nominal flange pose), stamped
with this host's wall clock plus ``clock_offset`` (the controller's clock). The stream follows the
robot's actual motion — moves and sweeps alike.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable

from services.robot_adapter.driver import Reading
from services.robot_adapter.egm.receiver import encode


class EgmSender:
    """Sends ``read()`` to ``target`` (host, port) at ``rate`` Hz in a thread; a context manager.

    Parameters
    ----------
    target : the EGM receiver's UDP address (the controller's ``UCdevice`` remote).
    read : the readings of now (a :class:`~services.robot_adapter.driver.RobotDriver`'s ``read``).
    rate : Hz, the EGM rate (250 on an IRC5 at 4 ms).
    clock_offset : s, the controller's clock minus this host's.
    """

    def __init__(
        self,
        target: tuple[str, int],
        read: Callable[[], Reading],
        *,
        rate: float = 250.0,
        clock_offset: float = 0.0,
    ) -> None:
        if not rate > 0:
            raise ValueError(f"rate: the EGM rate must be positive, got {rate}")
        self._target, self._read, self._period, self._offset = target, read, 1.0 / rate, clock_offset
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="egm-sender", daemon=True)
        self.sent = 0
        self.failed = 0

    def __enter__(self) -> EgmSender:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self._sock.close()

    def _run(self) -> None:
        seqno, next_tick = 0, time.monotonic()
        while not self._stop.is_set():
            seqno += 1
            reading = self._read()
            stamp = time.time() + self._offset
            try:
                self._sock.sendto(encode(seqno, stamp, reading.q, reading.T_B_E), self._target)
                self.sent += 1
            except OSError:  # nobody listening yet (ICMP unreachable): a controller keeps sending
                self.failed += 1
            next_tick += self._period
            self._stop.wait(max(0.0, next_tick - time.monotonic()))
