"""Simulated pose sets: the equal-posture pairs of the reference method [6].

The candidate generators (:func:`libcal.planning.uniform_joint_poses`,
:func:`libcal.planning.physical_poses`) are production geometry and live in :mod:`libcal.planning`.
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.kinematics import RobotModel, forward_kinematics, solve_ik
from libcal.planning._candidates import physical_poses, uniform_joint_poses
from libcal.volume import MeasurementVolume


def equal_posture_partners(
    robot: RobotModel,
    q1: FloatArray,
    rng: np.random.Generator,
    shift_range: tuple[float, float],
) -> tuple[FloatArray, np.ndarray]:
    """Partner poses ``(N, n)`` rad with the nominal flange orientation of ``q1`` ``(N, n)`` kept and
    the flange origin moved by a random vector of length in ``shift_range`` mm.

    Returns the partners and a boolean ``(N,)`` telling which were reachable inside the limits.
    """
    T = forward_kinematics(robot, q1)
    direction = rng.normal(size=(len(q1), 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    T[:, :3, 3] += direction * rng.uniform(*shift_range, size=(len(q1), 1))
    sol = solve_ik(robot, T, q1)
    return sol.q, sol.converged


def equal_posture_pairs(
    robot: RobotModel,
    n_pairs: int,
    rng: np.random.Generator,
    *,
    shift_range: tuple[float, float] = (100.0, 300.0),
) -> FloatArray:
    """Pairs of joint readings ``(n_pairs, 2, n_joints)`` rad: equal flange orientation, shifted origin.

    The first pose of each pair is uniform over the joint limits (as in the seed); the second keeps
    its nominal flange orientation and moves the flange origin by ``shift_range`` mm — what the
    reference TCP-style method [6] needs. Unreachable partners are redrawn.
    """
    out = np.zeros((0, 2, robot.n_joints))
    while len(out) < n_pairs:
        q1 = uniform_joint_poses(robot, 2 * (n_pairs - len(out)) + 4, rng)
        q2, ok = equal_posture_partners(robot, q1, rng, shift_range)
        out = np.concatenate([out, np.stack([q1[ok], q2[ok]], axis=1)])
    return out[:n_pairs]


def physical_equal_posture_pairs(
    nominal: CellModel,
    volume: MeasurementVolume,
    n_pairs: int,
    rng: np.random.Generator,
    *,
    sphere_radius: float = 30.0,
    shift_range: tuple[float, float] = (20.0, 60.0),
) -> FloatArray:
    """Equal-posture pairs ``(n_pairs, 2, n_joints)`` rad whose both poses the scanner can see.

    The first pose comes from :func:`physical_poses`; the partner translates the flange by
    ``shift_range`` mm and is kept only if its sphere (by ``nominal``) stays inside the volume.
    """
    out = np.zeros((0, 2, nominal.robot.n_joints))
    while len(out) < n_pairs:
        q1 = physical_poses(nominal, volume, 2 * (n_pairs - len(out)) + 4, rng, sphere_radius=sphere_radius)
        q2, ok = equal_posture_partners(nominal.robot, q1, rng, shift_range)
        ok &= volume.contains(nominal.predict_centres(q2), margin=sphere_radius)
        out = np.concatenate([out, np.stack([q1[ok], q2[ok]], axis=1)])
    return out[:n_pairs]
