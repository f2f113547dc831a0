"""The robot-controller interface, and a simulated robot behind it.

:class:`RobotDriver` is what a controller adapter implements: :class:`SimulatedRobot` here, the
ABB controller over Robot Web Services in :mod:`services.robot_adapter.abb.rws`. A driver that can
also sweep about its pose while a line profiler records (:class:`SweepingDriver`) serves
``robot/sweep``: the simulated robot (a sine) and the RWS driver (``GcServer``'s sweep request: three
timed joint moves through ``q_ref ± dq``, see :mod:`services.robot_adapter.abb.rws`).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from libcal import CellModel, FloatArray
from libcal.frames import make_transform
from libcal.kinematics import forward_kinematics
from libcal.noise import repeatability_sigma
from services.bus import Refused


@dataclass(frozen=True, eq=False)
class Reading:
    """What the controller reports.

    Attributes
    ----------
    q : (n,) joint readings, rad.
    T_B_E : (4, 4) the controller's nominal flange pose at ``q`` in {B}, mm.
    moving : whether a move is under way.
    simulated_T_B_E : (4, 4) true flange pose (simulation only), or None.
    """

    q: FloatArray
    T_B_E: FloatArray
    moving: bool
    simulated_T_B_E: FloatArray | None = None


class RobotDriver(Protocol):
    """A robot controller: read joints and flange pose, move to joint targets."""

    @property
    def joint_limits(self) -> FloatArray:
        """(n, 2) lower and upper limits of the joint readings, rad."""
        ...

    def read(self) -> Reading:
        """The current readings."""
        ...

    def move(self, q: FloatArray, speed: float | None) -> float:
        """Move to joint targets ``q`` (n,) rad at ``speed`` rad/s (None: the default); block
        until settled and return the motion time, s. Raises :class:`Refused` for targets the
        controller will not take."""
        ...


class SweepingDriver(RobotDriver, Protocol):
    """A controller that sweeps its joints about the current pose, forward and back, once."""

    def sweep(self, dq: FloatArray, duration: float) -> float:
        """Run ``q(t) = q_ref + sin(2π t / duration)·dq`` (rad) for ``0 ≤ t ≤ duration`` s in real
        time, ``q_ref`` the current joints; block until back and return the wall-clock time
        (``time.time()``) of ``t = 0``. Raises :class:`Refused` when ``q_ref ± dq`` leaves the
        joint limits or the robot is moving."""
        ...


def check_targets(q: FloatArray, limits: FloatArray) -> FloatArray:
    """``q`` as an (n,) float array inside ``limits`` (n, 2) rad, or :class:`Refused` naming why."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (len(limits),):
        raise Refused(f"q: the robot has {len(limits)} joints, got {q.size} targets")
    bad = np.flatnonzero((q < limits[:, 0]) | (q > limits[:, 1]))
    if len(bad):
        i = int(bad[0])
        raise Refused(
            f"q: joint {i + 1} target {q[i]:.4f} rad is outside its limits "
            f"[{limits[i, 0]:.4f}, {limits[i, 1]:.4f}] rad"
        )
    return q


class SimulatedRobot:
    """A robot with true kinematics (DH errors), motion time and repeatability scatter.

    Motion time is the largest joint travel over ``speed`` (rad/s) times ``time_scale`` (0 for
    instant moves in tests). After each move the true flange position scatters isotropically with
    the σ of the ISO 9283 repeatability ``repeatability`` (mm); the joint readings and the nominal
    flange pose do not show it, as on a real robot.
    """

    def __init__(
        self,
        true: CellModel,
        nominal: CellModel,
        rng: np.random.Generator,
        *,
        speed: float = 1.0,
        time_scale: float = 1.0,
        repeatability: float = 0.11,
        home: FloatArray | None = None,
    ) -> None:
        self._true = true.robot
        self._nominal = nominal.robot
        self._rng = rng
        self._speed = speed
        self._time_scale = time_scale
        self._sigma = repeatability_sigma(repeatability)
        n = self._nominal.n_joints
        self._q: FloatArray = np.zeros(n) if home is None else np.asarray(home, dtype=np.float64)
        self._scatter: FloatArray = np.zeros(3)
        self._moving = False
        #: the sweep under way: (q_ref, dq, wall-clock start, duration), or None
        self._sweep: tuple[FloatArray, FloatArray, float, float] | None = None
        self._lock = threading.Lock()

    @property
    def joint_limits(self) -> FloatArray:
        """(n, 2) rad, of the controller's (nominal) model."""
        return self._nominal.joint_limits

    def read(self) -> Reading:
        """Joint readings, nominal flange pose, and the true (scattered) flange pose; during a
        sweep, those of the instant of reading."""
        with self._lock:
            q, scatter, moving, sweep = self._q.copy(), self._scatter.copy(), self._moving, self._sweep
        if sweep is not None:
            q_ref, dq, start, duration = sweep
            phase = min(max(time.time() - start, 0.0), duration) / duration
            q = q_ref + np.sin(2.0 * np.pi * phase) * dq
        true = forward_kinematics(self._true, q[None])[0]
        true = make_transform(np.eye(3), scatter) @ true
        return Reading(q, forward_kinematics(self._nominal, q[None])[0], moving, true)

    def move(self, q: FloatArray, speed: float | None) -> float:
        """Check, travel (sleeping the motion time), then settle with a new scatter."""
        target = check_targets(q, self.joint_limits)
        with self._lock:
            if self._moving:
                raise Refused("the robot is already moving")
            self._moving = True
            start = self._q.copy()
        try:
            duration = float(np.max(np.abs(target - start))) / (speed or self._speed)
            time.sleep(duration * self._time_scale)
        finally:
            with self._lock:
                self._q = target
                self._scatter = self._rng.normal(0.0, self._sigma, 3)
                self._moving = False
        return duration

    def sweep(self, dq: FloatArray, duration: float) -> float:
        """Sweep about the current joints in real time (``time_scale`` does not apply: a profiler
        records it); the scatter of the pose holds throughout. See :class:`SweepingDriver`."""
        dq = np.asarray(dq, dtype=np.float64)
        if not np.isfinite(duration) or duration <= 0:
            raise Refused(f"duration_s: a sweep takes a positive time, got {duration}")
        with self._lock:
            if self._moving:
                raise Refused("the robot is already moving")
            q_ref = self._q.copy()
            if dq.shape != q_ref.shape:
                raise Refused(f"dq: the robot has {len(q_ref)} joints, got {dq.size} amplitudes")
            for end in (q_ref + dq, q_ref - dq):
                check_targets(end, self.joint_limits)
            start = time.time()
            self._moving, self._sweep = True, (q_ref, dq, start, duration)
        try:
            time.sleep(max(0.0, start + duration - time.time()))
        finally:
            with self._lock:
                self._moving, self._sweep = False, None
        return start
