"""The line-profile scanner: profiles taken while the robot sweeps the part through the laser
line, assembled into a cloud in {S} on the robot's EGM pose stream.

A scan records one sweep forward and back (``sweep_s``): the profiles the source delivered in
that time and the EGM samples around it. The latency ``τ = t_robot − t_scanner`` is the one given,
or estimated from the sweep itself (:func:`libcal.profiles.estimate_latency`: both passes must
put the sphere in one place). Both passes are then assembled (:func:`libcal.profiles.
assemble_profiles`) at the reference pose — the robot adapter's reading of the pose the sweep is
about — which is the pose the cloud is paired with.

In a calibration job the robot makes the sweep: :func:`sweep_amplitude` picks the joint
amplitude that carries the sphere across the laser plane and back about the calibration pose, the
scanner adapter asks the robot adapter for it (``robot/sweep``) while it records, and the EGM
stream is the robot's own feedback of that motion.

:class:`SimulatedProfiler` is a profile source with its own clock: it profiles the sphere the
simulated robot sweeps (:func:`libcal.simulation.joint_sweep`: the sweep the robot reports it ran,
or the fixed swing the EGM emulator is started with) and stamps the profiles on a clock
``clock_offset`` s off this host's.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from libcal import CellModel, RobotModel, forward_kinematics
from libcal._validation import FloatArray
from libcal.frames import transform_points
from libcal.profiles import ProfileSet, Sweep, assemble_profiles, estimate_latency
from libcal.simulation import LaserScanner, joint_sweep, scan_profiles
from services.bus import Refused
from services.robot_adapter.egm import EgmReceiver, EgmStreamError
from services.robot_adapter.egm.receiver import stream_arrays


class ProfileSource(Protocol):
    """A line profiler: the profiles it took between two host times."""

    def profiles(self, start: float, stop: float) -> ProfileSet:
        """Profiles acquired between ``time.monotonic()`` values ``start`` and ``stop``, stamped
        on the profiler's clock (s), points ``(x_L, z_L)`` mm in the laser plane."""
        ...


@dataclass(frozen=True)
class SimulatedProfiler:
    """A profiler at the origin of {S}, laser plane ``y_S = 0``, seeing the criterion sphere on a
    robot that swings its joints (``q_ref``, ``dq`` rad, ``period`` s, ``epoch`` wall-clock s).

    ``robot`` and ``cell`` (``T_S_B``, ``c_E``) place the sphere; stamps are wall-clock time plus
    ``clock_offset``; ``rate`` profiles per second. ``once``: the robot sweeps one period from
    ``epoch`` and stands at ``q_ref`` before and after (a sweep about a pose), not for ever.
    """

    robot: RobotModel
    cell: CellModel
    q_ref: FloatArray
    dq: FloatArray
    period: float
    epoch: float
    clock_offset: float
    rng: np.random.Generator
    rate: float = 500.0
    pitch_scale: float = 3.0
    scanner: LaserScanner | None = None
    once: bool = False

    def profiles(self, start: float, stop: float) -> ProfileSet:
        """The profiles of the window, computed from the motion at the wall-clock instants."""
        to_wall = time.time() - time.monotonic()
        t = np.arange(start + to_wall, stop + to_wall, 1.0 / self.rate)
        moving = np.clip(t, self.epoch, self.epoch + self.period) if self.once else t
        q = joint_sweep(self.q_ref, self.dq, self.period, self.epoch, moving)
        T_S_E = self.cell.T_S_B @ forward_kinematics(self.robot, q)
        centres = transform_points(T_S_E, self.cell.c_E)
        stem = T_S_E[0, :3, 3] - centres[0]
        return scan_profiles(
            centres,
            stem / np.linalg.norm(stem),
            t + self.clock_offset,
            self.rng,
            scanner=self.scanner,
            pitch_scale=self.pitch_scale,
        )


@dataclass(frozen=True, eq=False)
class ProfileScan:
    """An assembled scan: the cloud ``(M, 3)`` float32 mm in {S} at the reference pose, the latency
    used (s), its σ (s; 0 when given) and whether it was estimated."""

    points: np.ndarray
    latency: float
    latency_std: float
    estimated: bool

    @property
    def source(self) -> str:
        how = f"estimated ±{1e3 * self.latency_std:.3f} ms" if self.estimated else "given"
        return f"profiles: latency {1e3 * self.latency:.3f} ms ({how}), {len(self.points)} points"


class ProfileScanner:
    """Records a sweep from a profile source and the EGM stream, and assembles it.

    Parameters
    ----------
    egm : the running EGM receiver.
    source : the profiler of a robot that sweeps on its own; None: every scan is given the sweep.
    T_S_B : (4, 4) the prior scanner pose (its rotation carries the robot's motion into {S}).
    sweep_s : s, the sweep's duration (forward and back).
    latency : s, given; None to estimate it from every scan.
    initial_latency : s, where the estimate starts (it need only be right to tens of ms).
    margin_s : s of EGM stream kept either side of the sweep; profiles closer than this to
        either end of the stream (at ``initial_latency``) are left out, so the latency may be off
        its starting value by up to this.
    """

    def __init__(
        self,
        egm: EgmReceiver,
        source: ProfileSource | None,
        T_S_B: FloatArray,
        rng: np.random.Generator,
        *,
        sweep_s: float = 2.0,
        latency: float | None = None,
        initial_latency: float = 0.0,
        margin_s: float = 0.1,
    ) -> None:
        self.egm, self.source, self.T_S_B, self.rng = egm, source, np.asarray(T_S_B), rng
        self.sweep_s, self.latency, self.initial_latency, self.margin_s = (
            sweep_s,
            latency,
            initial_latency,
            margin_s,
        )

    def scan(
        self, T_B_E_ref: FloatArray, run_sweep: Callable[[], ProfileSource] | None = None
    ) -> ProfileScan:
        """One sweep assembled at ``T_B_E_ref`` (4, 4) mm.

        ``run_sweep`` makes the robot sweep (blocking until it is back) and returns the source that
        profiled it; None: the robot sweeps on its own, ``sweep_s`` s are recorded from
        ``source``. The EGM stream and the profiles are taken ``margin_s`` either side.

        Raises
        ------
        Refused
            The EGM stream lost packets, delivered late or fell silent during the sweep, the
            profiler delivered too little, or the latency could not be estimated: the cause named.
        """
        try:
            self.egm.latest(timeout=1.0)
        except EgmStreamError as exc:
            raise Refused(f"profiles: {exc}") from exc
        begin = time.monotonic()
        time.sleep(self.margin_s)
        if run_sweep is None:
            if self.source is None:
                raise Refused("profiles: no sweep to record — the scan needs the robot's sweep")
            time.sleep(self.sweep_s)
            source = self.source
        else:
            source = run_sweep()
        time.sleep(self.margin_s)
        end = time.monotonic()
        time.sleep(self.egm.max_delay)  # the stream's last packets may still be on their way
        try:
            samples = self.egm.window(begin, end + self.egm.max_delay)
        except EgmStreamError as exc:
            raise Refused(f"profiles: the sweep's pose stream is broken: {exc}") from exc
        times, _, poses = stream_arrays(samples)
        profiles = source.profiles(begin + self.margin_s, end - self.margin_s)
        # Only profiles the stream covers, with the margin to spare for the latency still unknown.
        on = profiles.times + self.initial_latency
        profiles = profiles.subset((on >= times[0] + self.margin_s) & (on <= times[-1] - self.margin_s))
        try:
            sweep = Sweep(profiles, times, poses, T_B_E_ref)
            if self.latency is None:
                est = estimate_latency([sweep], self.T_S_B, self.rng, initial=self.initial_latency)
                latency, std = est.latency, est.std
            else:
                latency, std = self.latency, 0.0
            cloud = assemble_profiles(profiles, times, poses, self.T_S_B, T_B_E_ref, latency)
        except ValueError as exc:
            raise Refused(f"profiles: {exc}") from exc
        return ProfileScan(np.asarray(cloud, dtype=np.float32), latency, std, self.latency is None)


def sweep_amplitude(nominal: CellModel, q_ref: FloatArray, reach: float = 40.0) -> FloatArray:
    """The joint amplitude ``dq`` (n,) rad of a sweep about ``q_ref`` (n,) rad that carries the
    sphere centre across the laser plane ``y_S = 0`` and back: to first order (the ``nominal``
    cell's centre Jacobian by central differences, least joint motion) along ``y_S`` by
    ``±(|y_S(q_ref)| + reach)`` mm, ``x_S`` and ``z_S`` held.

    ``reach`` (mm) is how far past the plane the centre goes: the sphere's radius and a margin.
    """
    q = np.asarray(q_ref, dtype=np.float64)
    h = 1e-6
    probes = np.vstack([q, q + h * np.eye(len(q)), q - h * np.eye(len(q))])
    centres = transform_points(nominal.T_S_B @ forward_kinematics(nominal.robot, probes), nominal.c_E)
    n = len(q)
    J = (centres[1 : n + 1] - centres[n + 1 :]).T / (2 * h)
    dq = np.linalg.lstsq(J, np.array([0.0, abs(centres[0, 1]) + reach, 0.0]), rcond=None)[0]
    return np.asarray(dq, dtype=np.float64)
