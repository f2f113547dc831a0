"""Candidate calibration poses: joint readings drawn inside the limits, and poses the scanner sees.

Production geometry: the planner (:func:`libcal.planning.plan_poses`) draws its candidates here,
and so do the simulations (:mod:`libcal.simulation`).
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.frames import invert, make_transform, rotvec_to_matrix
from libcal.kinematics import RobotModel, solve_ik_multistart
from libcal.volume import MeasurementVolume


def uniform_joint_poses(robot: RobotModel, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` joint readings ``(n, n_joints)`` rad drawn uniformly inside the joint limits (seed §IV)."""
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    return np.asarray(rng.uniform(lo, hi, size=(n, robot.n_joints)))


def _rotation_taking(u: FloatArray, v: FloatArray) -> FloatArray:
    """Rotations ``(N, 3, 3)`` taking unit vectors ``u`` (3,) onto ``v`` (N, 3) along the shortest arc."""
    axis = np.cross(u, v)
    s = np.linalg.norm(axis, axis=1, keepdims=True)
    c = v @ u
    angle = np.arctan2(s[:, 0], c)
    safe = np.where(s > 1e-12, s, 1.0)
    return rotvec_to_matrix(axis / safe * angle[:, None])


def physical_poses(
    nominal: CellModel,
    volume: MeasurementVolume,
    n: int,
    rng: np.random.Generator,
    *,
    sphere_radius: float = 30.0,
    stem_cone_deg: float = 60.0,
    ik_starts: int = 8,
    probe: int = 200,
    max_tries_per_pose: int = 20,
) -> FloatArray:
    """``n`` joint readings ``(n, n_joints)`` rad for which the scanner sees the whole sphere cap.

    The sphere centre is drawn uniformly in the measurement volume shrunk by the radius; the stem
    (flange origin → sphere centre) is drawn uniformly within ``stem_cone_deg`` of pointing straight
    at the scanner from behind the sphere, so the stem is never between sphere and scanner; the
    rotation about the stem is uniform. Each target is solved by multi-start inverse kinematics on
    ``nominal`` (the model the robot controller uses) inside the joint limits; unreachable targets
    are redrawn.

    Raises
    ------
    ValueError
        Fewer than one target in ``max_tries_per_pose`` is reachable once ``probe`` were drawn
        (the scanner looks where the robot cannot put the sphere), or more than
        ``max_tries_per_pose · n + probe`` targets were drawn for ``n`` poses — the set-up
        (``T_S_B``, ``c_E``, the volume) does not fit the robot.
    """
    robot = nominal.robot
    c_E = nominal.c_E
    stem_E = -c_E / np.linalg.norm(c_E)  # from the sphere centre towards the flange, in {E}
    cos_max = np.cos(np.deg2rad(stem_cone_deg))
    T_B_S = invert(nominal.T_S_B)
    found: list[FloatArray] = []
    count = tried = 0
    while count < n:
        hopeless = tried >= probe and count * max_tries_per_pose < tried
        if hopeless or tried > max_tries_per_pose * n + probe:
            raise ValueError(
                f"set-up: {count} of {tried} sphere positions drawn in the measurement volume are "
                f"reachable by {robot.name} with the stem behind the sphere ({n} needed); check the "
                "scanner pose T_S_B (does the scanner look at the robot's workspace?), c_E and the volume"
            )
        m = max(8, 2 * (n - count))
        tried += m
        centre = volume.sample(m, rng, margin=sphere_radius)
        away = centre / np.linalg.norm(centre, axis=1, keepdims=True)
        # Uniform direction in the cone around `away` (the stem points away from the scanner).
        cos_t = rng.uniform(cos_max, 1.0, size=m)
        phi = rng.uniform(0, 2 * np.pi, size=m)
        sin_t = np.sqrt(1 - cos_t**2)
        local = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=1)
        stem_S = np.einsum("nij,nj->ni", _rotation_taking(np.array([0.0, 0.0, 1.0]), away), local)
        spin = rotvec_to_matrix(stem_S * rng.uniform(-np.pi, np.pi, size=(m, 1)))
        R_S_E = spin @ _rotation_taking(stem_E, stem_S)
        p_S_E = centre - np.einsum("nij,j->ni", R_S_E, c_E)
        T_B_E = T_B_S @ make_transform(R_S_E, p_S_E)
        sol = solve_ik_multistart(robot, T_B_E, rng, n_starts=ik_starts)
        found.append(sol.q[sol.converged])
        count += int(sol.converged.sum())
    return np.concatenate(found)[:n]
