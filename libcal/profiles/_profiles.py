"""Line-profile scans: timestamped profiles in the laser plane and their assembly into a cloud.

A fixed line scanner measures, at each trigger, a profile of points in its laser plane. The plane
is ``y_L = 0`` of the laser frame {L}, placed in {S} by ``T_S_L`` (identity for the project's
profiler: the plane ``y_S = 0``, as :func:`libcal.simulation.scan_sweep`); a profile point is
``(x_L, z_L)`` mm. The robot moves the part through the plane; its pose stream (controller
clock) says where the flange was when each profile was taken, once the scanner's stamp is moved
onto the robot's clock by the latency ``τ``: ``t_robot = t_scanner + τ`` (s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array, as_transform
from libcal.frames import invert, transform_points
from libcal.profiles._se3 import check_stream, interpolate_poses


@dataclass(frozen=True, eq=False)
class ProfileSet:
    """Profiles of one scan, batch-first.

    Attributes
    ----------
    times : (K,) s, each profile's stamp on the scanner's clock.
    points : (M, 2) mm, ``(x_L, z_L)`` of every point in the laser plane.
    profile : (M,) int, the index into ``times`` of each point's profile.
    """

    times: FloatArray
    points: FloatArray
    profile: np.ndarray

    def __post_init__(self) -> None:
        t = as_array(self.times, (None,), "times")
        p = as_array(self.points, (None, 2), "points")
        k = np.asarray(self.profile)
        if k.shape != (len(p),) or not np.issubdtype(k.dtype, np.integer):
            raise ValueError(f"profile: expected ({len(p)},) integer indices, got {k.shape} {k.dtype}")
        if len(k) and (k.min() < 0 or k.max() >= len(t)):
            raise ValueError(f"profile: indices must lie in [0, {len(t)}), got [{k.min()}, {k.max()}]")
        for name, value in (("times", t), ("points", p), ("profile", k)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def subset(self, keep: np.ndarray) -> ProfileSet:
        """The profiles selected by the (K,) bool mask ``keep``, renumbered."""
        new_index = np.cumsum(keep) - 1
        mask = keep[self.profile]
        return ProfileSet(self.times[keep], self.points[mask], new_index[self.profile[mask]])


def plane_points_S(profiles: ProfileSet, T_S_L: FloatArray) -> FloatArray:
    """The profile points ``(M, 3)`` in {S} as measured (at their own instant)."""
    p = profiles.points
    p_L = np.column_stack([p[:, 0], np.zeros(len(p)), p[:, 1]])
    return transform_points(T_S_L, p_L)


def assemble_profiles(
    profiles: ProfileSet,
    robot_times: Any,
    T_B_E: Any,
    T_S_B: Any,
    T_B_E_ref: Any,
    latency: float,
    *,
    T_S_L: Any = None,
) -> FloatArray:
    """The cloud ``(M, 3)`` mm in {S} that the profiles would give with the part held at the
    reference pose: each point is moved by the part's motion between its profile and the reference.

    A point measured at scanner time ``t`` sits on the part at ``p_E = T_E_B(t+τ) T_B_S p_S``;
    with the part at the reference pose it is at ``T_S_B T_B_E,ref p_E``. The flange pose at
    ``t+τ`` is interpolated on SE(3) from the robot's stream (:func:`interpolate_poses`).
    ``T_S_B`` (the prior or current calibration) enters only through the motion: for a sweep by
    pure translation only its rotation matters.

    Parameters
    ----------
    profiles : the scan's profiles (scanner clock).
    robot_times : (N,) s, the robot's pose stream times (robot clock), strictly increasing.
    T_B_E : (N, 4, 4) the stream's flange poses in {B}, mm.
    T_S_B : (4, 4) the robot base in {S}.
    T_B_E_ref : (4, 4) the reference flange pose (the one the cloud is paired with), mm.
    latency : s, ``τ = t_robot − t_scanner`` for one instant.
    T_S_L : (4, 4) the laser frame in {S}; identity when None.

    Returns
    -------
    (M, 3) mm in {S}, in the order of ``profiles.points``.

    Raises
    ------
    ValueError
        Bad shapes or non-finite values (naming the argument), a stream that does not increase,
        or a profile whose robot time ``t + τ`` lies outside the stream (naming the time).
    """
    t, P = check_stream(robot_times, T_B_E, "T_B_E")
    S_B = as_transform(T_S_B, "T_S_B")
    ref = as_transform(T_B_E_ref, "T_B_E_ref")
    S_L = np.eye(4) if T_S_L is None else as_transform(T_S_L, "T_S_L")
    if not np.isfinite(latency):
        raise ValueError(f"latency: expected a finite time in s, got {latency}")
    if len(profiles.times) == 0:
        return np.empty((0, 3))
    poses = interpolate_poses(t, P, profiles.times + latency)
    # The part's motion from profile k back to the reference, in {S}: T_S_B T_B_E,ref T_E_B,k T_B_S.
    motion = S_B @ ref @ invert(poses) @ invert(S_B)
    return transform_points(motion[profiles.profile], plane_points_S(profiles, S_L))


def split_passes(
    profiles: ProfileSet,
    robot_times: Any,
    T_B_E: Any,
    T_S_B: Any,
    latency: float = 0.0,
    *,
    T_S_L: Any = None,
    min_speed: float = 1.0,
) -> tuple[ProfileSet, ProfileSet]:
    """The forward and the backward pass of a sweep: profiles taken while the flange crossed the
    laser plane along ``+y_L`` and along ``−y_L`` (in {S}), at more than ``min_speed`` mm/s.

    Parameters
    ----------
    profiles, robot_times, T_B_E, T_S_B, latency, T_S_L : as :func:`assemble_profiles`; the
        latency need only be known to a fraction of the pass time.
    min_speed : mm/s; profiles taken while the flange moved slower across the plane (turning
        points, rest) belong to neither pass.

    Returns
    -------
    (forward, backward) profile sets.

    Raises
    ------
    ValueError
        As :func:`assemble_profiles`, or fewer than 2 profiles.
    """
    t, P = check_stream(robot_times, T_B_E, "T_B_E")
    S_B = as_transform(T_S_B, "T_S_B")
    S_L = np.eye(4) if T_S_L is None else as_transform(T_S_L, "T_S_L")
    if len(profiles.times) < 2:
        raise ValueError(f"profiles: a sweep needs at least 2 profiles, got {len(profiles.times)}")
    normal_B = S_B[:3, :3].T @ S_L[:3, 1]
    origin = interpolate_poses(t, P, np.clip(profiles.times + latency, t[0], t[-1]))[:, :3, 3]
    speed = np.gradient(origin @ normal_B) / np.gradient(profiles.times)
    return profiles.subset(speed > min_speed), profiles.subset(speed < -min_speed)
