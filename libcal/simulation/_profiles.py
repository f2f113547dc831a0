"""A simulated line profiler and the robot's sweep: timestamped profiles of the moving sphere.

The profiler is the sensor of :mod:`libcal.simulation._scanner` reduced to its laser plane
``y_S = 0`` (a fan of rays from the origin of {S}); the sphere is wherever the robot has it at the
instant of each profile. Clocks are the caller's: the profiles carry the stamps it gives.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array, as_transform
from libcal.cell import CellModel
from libcal.frames import transform_points
from libcal.profiles import ProfileSet, Sweep
from libcal.simulation._scanner import (
    LaserScanner,
    SphereTarget,
    _check_scale,
    _check_scene,
    _footprint_corners,
    _measure_rays,
    _tangent_range,
)


def sweep_motion(T_B_E_ref: Any, direction_B: Any, amplitude: float, period: float, times: Any) -> FloatArray:
    """Flange poses ``(N, 4, 4)`` of a sweep forward and back: ``T_B_E_ref`` translated by
    ``s(t)·direction_B`` with ``s(t) = −amplitude·cos(2πt/period)``.

    Over one period the flange goes from ``−amplitude`` through the reference (``s = 0``, at
    ``t = period/4``) to ``+amplitude`` (forward pass) and back (through the reference at
    ``3·period/4``). Speed at the reference: ``2π·amplitude/period`` mm/s.

    Parameters
    ----------
    T_B_E_ref : (4, 4) the reference flange pose in {B}, mm.
    direction_B : (3,) unit vector in {B}, the sweep direction.
    amplitude : mm, > 0.
    period : s, > 0.
    times : (N,) s.

    Raises
    ------
    ValueError
        Bad shapes, a direction that is not unit, or a non-positive amplitude or period.
    """
    ref = as_transform(T_B_E_ref, "T_B_E_ref")
    v = as_array(direction_B, (3,), "direction_B")
    if abs(np.linalg.norm(v) - 1.0) > 1e-6:
        raise ValueError(f"direction_B: expected a unit vector, got norm {np.linalg.norm(v):.6g}")
    if not (amplitude > 0 and period > 0):
        raise ValueError(f"amplitude, period: must be positive, got {amplitude} mm, {period} s")
    t = as_array(times, (None,), "times")
    s = -amplitude * np.cos(2.0 * np.pi * t / period)
    T = np.repeat(ref[None], len(t), axis=0)
    T[:, :3, 3] += s[:, None] * v
    return T


def joint_sweep(q_ref: Any, dq: Any, period: float, epoch: float, times: Any) -> FloatArray:
    """Joints ``(N, n)`` rad of a robot swinging about ``q_ref``:
    ``q(t) = q_ref + sin(2π(t − epoch)/period)·dq`` (``t`` s on any clock, ``epoch`` on the same).

    Raises
    ------
    ValueError
        ``q_ref`` and ``dq`` of different lengths, non-finite values, or a non-positive period.
    """
    q0 = as_array(q_ref, (None,), "q_ref")
    amp = as_array(dq, (len(q0),), "dq")
    if not period > 0:
        raise ValueError(f"period: must be positive s, got {period}")
    t = as_array(times, (None,), "times")
    return np.asarray(q0 + np.sin(2.0 * np.pi * (t - epoch) / period)[:, None] * amp)


def scan_profiles(
    centres_S: Any,
    stem_S: Any,
    stamps: Any,
    rng: np.random.Generator,
    *,
    scanner: LaserScanner | None = None,
    target: SphereTarget | None = None,
    pitch_scale: float = 1.0,
) -> ProfileSet:
    """Profiles of the sphere in the laser plane ``y_S = 0``, one per row of ``centres_S``.

    Profile ``k`` sees the sphere (with its stem and chuck, which occlude) centred at
    ``centres_S[k]``, stem along ``stem_S``: the part moves by translation between profiles. The
    noise, dropouts and spikes are those of ``scanner`` (:func:`~libcal.simulation.scan_sweep`'s
    model); points are kept in the plane's coordinates ``(x_S, z_S)``.

    Parameters
    ----------
    centres_S : (K, 3) mm, the sphere centre in {S} at each profile's instant.
    stem_S : (3,) unit vector in {S}, from the sphere centre towards the flange.
    stamps : (K,) s, each profile's stamp (the scanner's clock).
    rng : the generator of all noise, dropouts and outliers.
    scanner : the sensor; ``LaserScanner()`` when None.
    target : the sphere and its mounting; ``SphereTarget()`` when None.
    pitch_scale : ≥ 1, coarsens the points along each profile.

    Returns
    -------
    ProfileSet
        ``times`` = ``stamps``; profiles that miss everything are kept with no points.

    Raises
    ------
    ValueError
        Bad shapes or non-finite values, ``stem_S`` not unit, ``pitch_scale`` < 1.
    """
    c = as_array(centres_S, (None, 3), "centres_S")
    t = as_array(stamps, (len(c),), "stamps")
    c0, s = _check_scene(c[0] if len(c) else np.zeros(3), stem_S)
    _check_scale(pitch_scale)
    scanner = LaserScanner() if scanner is None else scanner
    target = SphereTarget() if target is None else target
    empty = ProfileSet(t, np.empty((0, 2)), np.empty(0, dtype=np.int64))
    if len(c) == 0 or np.any(c[:, 2] <= 0):
        return empty
    vol = scanner.volume
    limit = float(vol.half_width(np.array(vol.near)) / vol.near)
    box = _tangent_range(
        np.concatenate([_footprint_corners(ck, s, target) for ck in (c.min(0), c.max(0))]), limit
    )
    if box is None:
        return empty
    du = float(scanner.pitch(np.array(np.mean(c[:, 2])))) * pitch_scale / float(np.mean(c[:, 2]))
    u = np.arange(box[0][0], box[1][0] + du, du)
    fan = np.column_stack([u, np.zeros_like(u), np.ones_like(u)])
    fan /= np.linalg.norm(fan, axis=1)[:, None]
    across = np.column_stack([fan[:, 2], np.zeros_like(u), -fan[:, 0]])
    # The scene frozen at profile 0's centre; profile k's rays start at −motion_k, and the point
    # keeps +motion_k: it is returned where the sensor saw it, at its own instant.
    motion = np.repeat(c - c0, len(fan), axis=0)
    d = np.tile(fan, (len(c), 1))
    lateral = np.tile(across, (len(c), 1))[:, None, :]
    cloud, kept = _measure_rays(scanner, -motion, d, motion, motion, c0, s, target, rng, lateral)
    return ProfileSet(t, cloud.points[:, [0, 2]], kept // len(fan))


def simulate_sweep(
    true: CellModel,
    T_B_E_ref: Any,
    direction_B: Any,
    latency: float,
    rng: np.random.Generator,
    *,
    amplitude: float = 40.0,
    period: float = 2.0,
    robot_rate: float = 250.0,
    profile_rate: float = 500.0,
    scanner: LaserScanner | None = None,
    pitch_scale: float = 1.0,
) -> Sweep:
    """One sweep forward and back (:func:`sweep_motion`) of the criterion sphere through the laser
    plane: the robot's stream (its clock is the true clock, ``robot_rate`` Hz, 0.1 s beyond the
    profiles on either side) and the profiles (``profile_rate`` Hz) stamped ``latency`` s behind.

    The sphere is where the true cell puts it: centre ``T_S_B·T_B_E(t)·c_E``, the stem from it
    towards the flange.

    Parameters
    ----------
    true : the true cell (``T_S_B``, ``c_E``).
    T_B_E_ref : (4, 4) the reference flange pose, mm; the sweep's middle.
    direction_B : (3,) unit vector in {B}, the sweep direction (it must cross the plane ``y_S = 0``).
    latency : s, ``t_robot − t_scanner``.
    rng : all scanner noise.
    amplitude, period : of the sweep, mm and s.
    robot_rate, profile_rate : Hz.
    scanner, pitch_scale : as :func:`scan_profiles`.

    Returns
    -------
    Sweep
        With ``T_B_E_ref`` as the reference.
    """
    if not (robot_rate > 0 and profile_rate > 0):
        raise ValueError(f"robot_rate, profile_rate: must be positive Hz, got {robot_rate}, {profile_rate}")
    t_robot = np.arange(-0.1, period + 0.1, 1.0 / robot_rate)
    t_true = np.arange(0.0, period, 1.0 / profile_rate)
    T_S_E = true.T_S_B @ sweep_motion(T_B_E_ref, direction_B, amplitude, period, t_true)
    centres = transform_points(T_S_E, true.c_E)
    stem = T_S_E[0, :3, 3] - centres[0]
    profiles = scan_profiles(
        centres, stem / np.linalg.norm(stem), t_true - latency, rng, scanner=scanner, pitch_scale=pitch_scale
    )
    robot = sweep_motion(T_B_E_ref, direction_B, amplitude, period, t_robot)
    return Sweep(profiles, t_robot, robot, as_transform(T_B_E_ref, "T_B_E_ref"))
