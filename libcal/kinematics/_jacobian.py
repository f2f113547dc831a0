"""Analytic Jacobians of the predicted sphere centre in {S} (seed eq. 7–13, in closed form).

A DH error of row i acts as a small motion of frame i-1 (``a_{i-1}``, ``α_{i-1}``: along / about
its x axis) or of frame i (``d_i``, ``θ_i``: along / about its z axis). A point ``p`` carried by the
flange then moves in {B} by ``ω × (p − o) + v`` with (ω, v) the axis of that motion and ``o`` the
origin of the frame it acts in — the column form of the differential operators of eq. (8).
A Hayati tilt ``β_{i-1}`` is a rotation about the ``y`` axis of frame i-1 after its twist,
``cos α_{i-1}·y_{i-1} + sin α_{i-1}·z_{i-1}``, through ``o_{i-1} + a_{i-1}·x_{i-1}``
(``Ry(β + δ) = Ry(β) Ry(δ)`` and Ry keeps y, so the axis is the same at any β).
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.kinematics._centre_chain import centre_and_jacobian
from libcal.kinematics._robot import RobotModel


def dh_point_jacobian(frames: FloatArray, p_B: FloatArray) -> FloatArray:
    """∂p_B/∂DH for points ``p_B`` (N, 3) mm carried by the flange → ``(N, 3, 4n)``.

    ``frames`` are ``T_B_i`` (N, n+1, 4, 4) from :func:`link_frames`; the columns follow the DH
    vector order ``[a_0.., α_0.., d_1.., θ_1..]``.
    """
    n = frames.shape[1] - 1
    x_prev = frames[:, :n, :3, 0]  # x axis of frame i-1, (N, n, 3)
    o_prev = frames[:, :n, :3, 3]
    z_i = frames[:, 1:, :3, 2]  # z axis of frame i
    o_i = frames[:, 1:, :3, 3]
    p = p_B[:, None, :]
    cols = [x_prev, _cross(x_prev, p - o_prev), z_i, _cross(z_i, p - o_i)]
    return np.concatenate(cols, axis=1).transpose(0, 2, 1)


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    """``u × v`` over the last axis (3) of two arrays of one shape, written out: ``np.cross``
    costs more in set-up than in arithmetic at these sizes."""
    out = np.empty(u.shape)
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


def tilt_point_jacobian(robot: RobotModel, frames: FloatArray, p_B: FloatArray) -> FloatArray:
    """∂p_B/∂β for the tilt rows of ``robot`` (points ``p_B`` (N, 3) mm on the flange) → ``(N, 3, t)``.

    Columns in :attr:`RobotModel.tilt_rows` order; ``frames`` as for :func:`dh_point_jacobian`.
    """
    rows = list(robot.tilt_rows or ())
    if not rows:
        return np.zeros((len(p_B), 3, 0))
    F = frames[:, rows]  # frame i-1 of each tilt row i, (N, t, 4, 4)
    ca, sa = np.cos(robot.alpha[rows]), np.sin(robot.alpha[rows])
    axis = ca[:, None] * F[..., :3, 1] + sa[:, None] * F[..., :3, 2]
    origin = F[..., :3, 3] + robot.a[rows][:, None] * F[..., :3, 0]
    return _cross(axis, p_B[:, None, :] - origin).transpose(0, 2, 1)


def sphere_centre_jacobian(
    robot: RobotModel, q: FloatArray, T_S_B: FloatArray, c_E: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Predicted sphere centres ``c_S`` (N, 3) mm and their Jacobian ``(N, 3, 4n + t + 9)``.

    The model is ``c_S = T_S_B · exp(D_B) · T_B_E(q; DH, β) · c_E``; the columns are the 4n DH
    parameters (mm / rad), the t tilts β of the robot's tilt rows (rad), then ``D_B`` =
    (translation ``d_B`` mm, rotation ``δ_B`` rad) applied in {B} as in eq. (9), then ``c_E``
    (mm, in {E}).

    Parameters
    ----------
    robot : RobotModel
    q : (N, n) joint readings, rad (trusted: callers validate).
    T_S_B : (4, 4) scanner-from-base transform.
    c_E : (3,) sphere centre in the flange frame, mm, or (N, 3) one point per pose.
    """
    # One pass over the chain axis by axis (libcal.kinematics._centre_chain): the columns above,
    # in {S} directly, three times faster than composing (N, 4, 4) frames.
    return centre_and_jacobian(robot, q, T_S_B, c_E)


def flange_twist_jacobian(frames: FloatArray) -> FloatArray:
    """Spatial differential motion of the flange in {B} per DH parameter → ``(N, 6, 4n)``.

    Rows are (d, δ) with a point ``p`` (in {B}) of the flange moving by ``δ × p + d``: the
    ``^S D`` of eq. (13) when expressed in {B}. Used by the paper's method (eq. 14–18).
    """
    n = frames.shape[1] - 1
    x_prev, o_prev = frames[:, :n, :3, 0], frames[:, :n, :3, 3]
    z_i, o_i = frames[:, 1:, :3, 2], frames[:, 1:, :3, 3]
    zero = np.zeros_like(x_prev)
    # A screw with axis w through o: rotation part w, translation part −w × o.
    trans = [x_prev, -np.cross(x_prev, o_prev), z_i, -np.cross(z_i, o_i)]
    rot = [zero, x_prev, zero, z_i]
    top = np.concatenate(trans, axis=1).transpose(0, 2, 1)
    bottom = np.concatenate(rot, axis=1).transpose(0, 2, 1)
    return np.concatenate([top, bottom], axis=1)
