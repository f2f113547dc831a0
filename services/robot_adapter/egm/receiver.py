"""Receive the controller's EGM stream (``EgmRobot`` over UDP) and keep it as timestamped samples.

The controller sends one ``EgmRobot`` per EGM cycle (4 ms at 250 Hz) to the UDP port configured
in its *Transmission Protocol* (``UCdevice``). Each carries a sequence number, the feedback
joints (degrees) and the flange pose (``tool0`` in ``wobj0``: mm and an ABB quaternion, w first)
with the controller's clock (``feedBack.time``). Units are converted here, once: joints to rad,
the pose to ``T_B_E`` (4×4, mm), the stamp to s.

A stream is trusted only while it is whole: a gap in the sequence numbers (lost packets) or a
packet that arrives more than ``max_delay`` after the stream's fastest delivery (late) makes
the window that contains it fail with :class:`EgmStreamError` naming what happened.
"""

from __future__ import annotations

import socket
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray
from libcal.frames import make_transform
from libcal.orientations import abb_quaternion_to_matrix, matrix_to_abb_quaternion
from services.robot_adapter.egm import egm_pb2


class EgmStreamError(RuntimeError):
    """The EGM stream cannot give the window asked for (lost or late packets, silence, bad data)."""


@dataclass(frozen=True, eq=False)
class EgmSample:
    """One ``EgmRobot`` message, in project units.

    Attributes
    ----------
    seqno : the controller's sequence number.
    stamp : s, ``feedBack.time`` on the controller's clock.
    q : (n,) joint feedback, rad.
    T_B_E : (4, 4) flange pose (tool0 in wobj0) in {B}, mm.
    received : s, this host's ``time.monotonic()`` at arrival.
    """

    seqno: int
    stamp: float
    q: FloatArray
    T_B_E: FloatArray
    received: float = 0.0


def decode(data: bytes, received: float = 0.0) -> EgmSample:
    """An ``EgmRobot`` datagram → :class:`EgmSample` (degrees → rad, ABB quaternion → rotation).

    Raises
    ------
    EgmStreamError
        Not an ``EgmRobot`` message, or one without the header sequence number, the feedback
        joints, pose or time.
    """
    msg = egm_pb2.EgmRobot()
    try:
        msg.ParseFromString(data)
    except Exception as exc:  # protobuf's DecodeError and friends
        raise EgmStreamError(f"EGM: a {len(data)}-byte datagram is not an EgmRobot message: {exc}") from exc
    fb = msg.feedBack
    for name, present in (
        ("header.seqno", msg.header.HasField("seqno")),
        ("feedBack.joints", len(fb.joints.joints) > 0),
        ("feedBack.cartesian", fb.cartesian.HasField("pos") and fb.cartesian.HasField("orient")),
        ("feedBack.time", fb.HasField("time")),
    ):
        if not present:
            raise EgmStreamError(f"EGM: message {msg.header.seqno}: {name} is missing")
    o, p = fb.cartesian.orient, fb.cartesian.pos
    R = abb_quaternion_to_matrix(np.array([[o.u0, o.u1, o.u2, o.u3]]))[0]
    return EgmSample(
        seqno=int(msg.header.seqno),
        stamp=fb.time.sec + 1e-6 * fb.time.usec,
        q=np.deg2rad(np.array(fb.joints.joints, dtype=np.float64)),
        T_B_E=make_transform(R, np.array([p.x, p.y, p.z])),
        received=received,
    )


def encode(seqno: int, stamp: float, q: FloatArray, T_B_E: FloatArray) -> bytes:
    """The ``EgmRobot`` datagram of a controller sample (rad → degrees, rotation → ABB quaternion):
    the inverse of :func:`decode`, as a controller in position streaming sends it."""
    msg = egm_pb2.EgmRobot()
    msg.header.seqno = seqno & 0xFFFFFFFF
    msg.header.tm = round(stamp * 1e3) & 0xFFFFFFFF
    msg.header.mtype = egm_pb2.EgmHeader.MSGTYPE_DATA
    fb = msg.feedBack
    fb.joints.joints.extend(np.rad2deg(np.asarray(q, dtype=np.float64)).tolist())
    x, y, z = (float(v) for v in T_B_E[:3, 3])
    fb.cartesian.pos.x, fb.cartesian.pos.y, fb.cartesian.pos.z = x, y, z
    w, qx, qy, qz = (float(v) for v in matrix_to_abb_quaternion(T_B_E[None, :3, :3])[0])
    o = fb.cartesian.orient
    o.u0, o.u1, o.u2, o.u3 = w, qx, qy, qz
    sec = int(np.floor(stamp))
    fb.time.sec, fb.time.usec = sec, round((stamp - sec) * 1e6)
    msg.motorState.state = egm_pb2.EgmMotorState.MOTORS_ON
    msg.mciState.state = egm_pb2.EgmMCIState.MCI_RUNNING
    msg.rapidExecState.state = egm_pb2.EgmRapidCtrlExecState.RAPID_RUNNING
    return msg.SerializeToString()


@dataclass(frozen=True)
class _Event:
    """A lost or late packet, or a bad datagram, by host arrival time."""

    received: float
    what: str


class EgmReceiver:
    """Listens on ``host:port`` (UDP) for the controller's EGM stream, keeping ``history`` s.

    Use as a context manager. ``port=0`` picks a free port (:attr:`port`).

    Parameters
    ----------
    host, port : where the controller sends (its ``UCdevice`` remote address and port).
    history : s of samples kept.
    max_delay : s, how much later than the stream's fastest delivery a packet may arrive.
    """

    def __init__(
        self, host: str = "127.0.0.1", port: int = 0, *, history: float = 30.0, max_delay: float = 0.05
    ) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.settimeout(0.1)
        self.port = int(self._sock.getsockname()[1])
        self._history = history
        self._max_delay = max_delay
        self._samples: deque[EgmSample] = deque()
        self._events: deque[_Event] = deque()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._min_lag = np.inf
        #: seqno → (host time the gap was seen, the packets before and after it, the gap in s)
        self._missing: dict[int, tuple[float, int, int, float]] = {}
        self._thread = threading.Thread(target=self._run, name="egm-receiver", daemon=True)

    @property
    def max_delay(self) -> float:
        """s, how much later than the stream's fastest delivery a packet may arrive."""
        return self._max_delay

    def __enter__(self) -> EgmReceiver:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop listening."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(1.0)
        self._sock.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            now = time.monotonic()
            try:
                sample = decode(data, now)
            except EgmStreamError as exc:
                self._note(now, str(exc))
                continue
            self._keep(sample, now)

    def _note(self, now: float, what: str) -> None:
        with self._lock:
            self._events.append(_Event(now, what))

    def _keep(self, s: EgmSample, now: float) -> None:
        lag = now - s.stamp
        with self._lock:
            last = self._samples[-1] if self._samples else None
            if last is not None and s.seqno <= last.seqno and s.stamp > last.stamp:
                last, self._min_lag = None, np.inf  # the controller restarted its stream
                self._missing.clear()
            self._min_lag = min(self._min_lag, lag)
            late = lag - self._min_lag
            if late > self._max_delay:
                self._missing.pop(s.seqno, None)
                self._events.append(
                    _Event(
                        now,
                        f"EGM: packet {s.seqno} arrived {1e3 * late:.0f} ms late "
                        f"(allowed {1e3 * self._max_delay:.0f} ms)",
                    )
                )
            if last is not None and s.seqno <= last.seqno:
                return  # out of order: reported above if late, else harmless but not kept
            if last is not None and s.seqno != last.seqno + 1:
                for k in range(last.seqno + 1, s.seqno):
                    self._missing[k] = (now, last.seqno, s.seqno, s.stamp - last.stamp)
            self._samples.append(s)
            while self._samples and now - self._samples[0].received > self._history:
                self._samples.popleft()
            while self._events and now - self._events[0].received > self._history:
                self._events.popleft()
            self._declare_lost(now)

    def _declare_lost(self, now: float) -> None:
        """Missing packets that did not turn up within ``max_delay``: lost (lock held)."""
        overdue = sorted(k for k, v in self._missing.items() if now - v[0] > self._max_delay)
        for k in overdue:
            seen, before, after, gap = self._missing.pop(k)
            self._events.append(
                _Event(
                    seen,
                    f"EGM: packet {k} lost between {before} and {after} "
                    f"({1e3 * gap:.0f} ms without feedback)",
                )
            )

    def latest(self, timeout: float = 1.0) -> EgmSample:
        """The newest sample, waiting up to ``timeout`` s for the first; :class:`EgmStreamError`
        when the controller is silent."""
        deadline = time.monotonic() + timeout
        while True:
            with self._lock:
                if self._samples and time.monotonic() - self._samples[-1].received < timeout:
                    return self._samples[-1]
            if time.monotonic() >= deadline:
                raise EgmStreamError(f"EGM: no feedback on UDP port {self.port} for {timeout:.1f} s")
            time.sleep(0.002)

    def window(self, start: float, stop: float) -> list[EgmSample]:
        """The samples received between host times ``start`` and ``stop`` (``time.monotonic()``).

        Raises
        ------
        EgmStreamError
            No sample in the window, or a lost or late packet (or an undecodable datagram) in it:
            the first late packet, else the first event (a packet still missing may be late).
        """
        with self._lock:
            self._declare_lost(time.monotonic())
            events = [e for e in self._events if start <= e.received <= stop + self._max_delay]
            got = [s for s in self._samples if start <= s.received <= stop]
        if events:
            # Packets that came, but late, are named first: one still missing may be late too.
            late = [e for e in events if " late " in e.what]
            first = late[0] if late else events[0]
            more = f" (and {len(events) - 1} more)" if len(events) > 1 else ""
            raise EgmStreamError(first.what + more)
        if len(got) < 2:
            raise EgmStreamError(
                f"EGM: {len(got)} samples on UDP port {self.port} in the {stop - start:.2f} s window"
            )
        return got


def stream_arrays(samples: list[EgmSample]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Times ``(N,)`` s (controller clock), joints ``(N, n)`` rad and poses ``(N, 4, 4)`` mm."""
    return (
        np.array([s.stamp for s in samples]),
        np.array([s.q for s in samples]),
        np.array([s.T_B_E for s in samples]),
    )
