"""Numerical inverse kinematics of any modified-DH robot: batched damped least squares."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_batch
from libcal.frames import matrix_to_rotvec
from libcal.kinematics._forward import _chain
from libcal.kinematics._robot import RobotModel


@dataclass(frozen=True)
class IKSolution:
    """Joint readings reaching target flange poses, with what was achieved.

    Attributes
    ----------
    q : (N, n) joint readings, rad.
    converged : (N,) bool — within tolerance *and* inside the joint limits.
    position_error : (N,) mm, flange-origin distance to the target.
    rotation_error : (N,) rad, angle of the remaining rotation.
    """

    q: FloatArray
    converged: np.ndarray
    position_error: FloatArray
    rotation_error: FloatArray


def flange_geometric_jacobian(frames: FloatArray) -> FloatArray:
    """Geometric Jacobian of the flange ``(N, 6, n)``: rows (linear mm/rad, angular) in {B}."""
    z = frames[:, 1:, :3, 2]
    o = frames[:, 1:, :3, 3]
    p = frames[:, -1, :3, 3][:, None, :]
    return np.concatenate([np.cross(z, p - o), z], axis=2).transpose(0, 2, 1)


def _pose_error(T: FloatArray, target: FloatArray) -> FloatArray:
    """Spatial error (N, 6) that moves ``T`` onto ``target``: (Δp mm, rotation vector rad)."""
    dp = target[:, :3, 3] - T[:, :3, 3]
    dR = target[:, :3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2)
    return np.concatenate([dp, matrix_to_rotvec(dR)], axis=1)


def solve_ik(
    robot: RobotModel,
    T_B_E: FloatArray,
    q_seed: FloatArray,
    *,
    max_iterations: int = 100,
    position_tol: float = 1e-6,
    rotation_tol: float = 1e-9,
    damping: float = 1e-3,
    length_scale: float = 1000.0,
) -> IKSolution:
    """Joint readings with ``forward_kinematics(robot, q) ≈ T_B_E``, from seeds ``q_seed``.

    Damped least squares (Levenberg–Marquardt) on the 6-D pose error, rotation weighted by
    ``length_scale`` mm/rad so millimetres and radians weigh alike; iterates for every pose at once.

    Parameters
    ----------
    robot : RobotModel (nominal or calibrated).
    T_B_E : (N, 4, 4) or (4, 4) target flange poses in {B}, mm.
    q_seed : (N, n) or (n,) starting joint readings, rad (broadcast to N).
    position_tol : mm; rotation_tol : rad — both must be met for ``converged``.
    """
    targets = as_batch(T_B_E, (4, 4), "T_B_E")
    n = robot.n_joints
    seeds = as_batch(q_seed, (n,), "q_seed")
    q = np.broadcast_to(seeds, (len(targets), n)).copy()
    W = np.array([1.0, 1.0, 1.0, length_scale, length_scale, length_scale])
    active = np.ones(len(q), dtype=bool)
    for _ in range(max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        frames = _chain(robot, q[idx])
        err = _pose_error(frames[:, -1], targets[idx])
        done = (np.linalg.norm(err[:, :3], axis=1) < position_tol) & (
            np.linalg.norm(err[:, 3:], axis=1) < rotation_tol
        )
        active[idx[done]] = False
        keep = ~done
        idx, frames, err = idx[keep], frames[keep], err[keep]
        if idx.size == 0:
            break
        J = flange_geometric_jacobian(frames) * W[None, :, None]
        e = err * W
        JJt = J @ np.swapaxes(J, 1, 2)
        lam = damping * (np.trace(JJt, axis1=1, axis2=2) / 6.0)[:, None, None]
        step = np.swapaxes(J, 1, 2) @ np.linalg.solve(JJt + lam * np.eye(6), e[..., None])
        # Projected step: a target reachable only outside the limits must not be reported reached.
        q[idx] = np.clip(q[idx] + step[..., 0], robot.joint_limits[:, 0], robot.joint_limits[:, 1])
    frames = _chain(robot, q)
    err = _pose_error(frames[:, -1], targets)
    pos, rot = np.linalg.norm(err[:, :3], axis=1), np.linalg.norm(err[:, 3:], axis=1)
    ok = (pos < position_tol * 10) & (rot < rotation_tol * 10 + 1e-12) & robot.within_limits(q)
    return IKSolution(q=q, converged=ok, position_error=pos, rotation_error=rot)


def solve_ik_multistart(
    robot: RobotModel,
    T_B_E: FloatArray,
    rng: np.random.Generator,
    *,
    n_starts: int = 8,
    q_seed: FloatArray | None = None,
) -> IKSolution:
    """:func:`solve_ik` from ``n_starts`` seeds per target (``q_seed`` first, then random in limits).

    Returns, for each target, the first converged solution within limits (or the last tried).
    ``rng`` draws the random seeds. Shapes as in :func:`solve_ik`.
    """
    targets = as_batch(T_B_E, (4, 4), "T_B_E")
    N, n = len(targets), robot.n_joints
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    best_q = np.zeros((N, n))
    best_ok = np.zeros(N, dtype=bool)
    best_pos = np.full(N, np.inf)
    best_rot = np.full(N, np.inf)
    for k in range(n_starts):
        todo = np.flatnonzero(~best_ok)
        if todo.size == 0:
            break
        if k == 0 and q_seed is not None:
            seeds = np.broadcast_to(as_batch(q_seed, (n,), "q_seed"), (N, n))[todo]
        else:
            seeds = rng.uniform(np.maximum(lo, -np.pi), np.minimum(hi, np.pi), size=(todo.size, n))
        sol = solve_ik(robot, targets[todo], seeds)
        better = sol.converged | (sol.position_error < best_pos[todo])
        sel = todo[better]
        best_q[sel] = sol.q[better]
        best_ok[sel] = sol.converged[better]
        best_pos[sel] = sol.position_error[better]
        best_rot[sel] = sol.rotation_error[better]
    return IKSolution(q=best_q, converged=best_ok, position_error=best_pos, rotation_error=best_rot)
