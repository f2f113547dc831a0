"""The sphere centre and its Jacobian in one pass over the chain, axis by axis (issue 16).

:func:`libcal.kinematics.sphere_centre_jacobian` is the inner loop of every calibration: a
Levenberg–Marquardt solve evaluates it 15–20 times. Composing ``(N, 4, 4)`` transforms costs
little arithmetic but a BLAS call per pose and joint, so here each frame is held as its axes and
origin, ``(3, N)`` arrays, and one joint is a handful of whole-array operations:

``Tx(a) Rx(α) Ry(β) Tz(d) Rz(θ)`` of frame i-1 (axes X, Y, Z, origin O) gives

- ``O' = O + a X``, ``Y' = cos α Y + sin α Z``, ``Z' = cos α Z − sin α Y`` (after ``Tx Rx``);
- ``X'' = cos β X − sin β Z'``, ``Z'' = sin β X + cos β Z'`` (after ``Ry``; β = 0 keeps them);
- frame i: ``O_i = O' + d Z''``, ``X_i = cos θ X'' + sin θ Y'``, ``Y_i = cos θ Y' − sin θ X''``,
  ``Z_i = Z''``.

The chain starts at ``T_S_B``, so every axis is in {S} and the Jacobian's columns come out in {S}
without a rotation per column (a cross product commutes with a rotation). The columns are those
of :mod:`libcal.kinematics._jacobian`: ``X_{i-1}``, ``X_{i-1} × (p − O_{i-1})``, ``Z_i``,
``Z_i × (p − O_i)`` per row, ``Y' × (p − O')`` per tilt row (its axis and origin are the
intermediate ``Y'`` and ``O'``), then ``R_S_B`` (``d_B``), ``R_S_B e_j × (p − t_S_B)``
(``δ_B``) and the flange axes (``c_E``).
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.kinematics._robot import RobotModel


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    """``u × v`` over axis -2 (3) of ``(..., 3, N)`` arrays, broadcast."""
    u0, u1, u2 = u[..., 0, :], u[..., 1, :], u[..., 2, :]
    v0, v1, v2 = v[..., 0, :], v[..., 1, :], v[..., 2, :]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-2)


def centre_and_jacobian(
    robot: RobotModel, q: FloatArray, T_S_B: FloatArray, c_E: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Centres ``c_S`` (N, 3) mm and Jacobian (N, 3, 4n + t + 9), as ``sphere_centre_jacobian``.

    ``q`` (N, n) rad trusted; ``c_E`` (3,) or per pose (N, 3) mm in {E}.
    """
    N, n = q.shape
    theta = (robot.direction * q + robot.theta_offset).T  # (n, N)
    ct, st = np.cos(theta)[:, None, :], np.sin(theta)[:, None, :]
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    R, t = T_S_B[:3, :3], T_S_B[:3, 3]
    X = np.empty((n + 1, 3, N))
    Y = np.empty((n + 1, 3, N))
    Z = np.empty((n + 1, 3, N))
    Org = np.empty((n + 1, 3, N))
    X[0], Y[0], Z[0], Org[0] = R[:, 0:1], R[:, 1:2], R[:, 2:3], t[:, None]
    tilts = robot.tilt_rows or ()
    Yt = np.empty((len(tilts), 3, N))
    Ot = np.empty((len(tilts), 3, N))
    for i in range(n):
        o1 = Org[i] + robot.a[i] * X[i]
        y1 = ca[i] * Y[i] + sa[i] * Z[i]
        z1 = ca[i] * Z[i] - sa[i] * Y[i]
        x2 = X[i]
        if i in tilts:
            k = tilts.index(i)
            Yt[k], Ot[k] = y1, o1
            beta = robot.beta[i]
            if beta != 0.0:
                cb, sb = np.cos(beta), np.sin(beta)
                x2, z1 = cb * x2 - sb * z1, sb * x2 + cb * z1
        Z[i + 1] = z1
        np.add(o1, robot.d[i] * z1, out=Org[i + 1])
        X[i + 1] = ct[i] * x2 + st[i] * y1
        Y[i + 1] = ct[i] * y1 - st[i] * x2
    c = np.asarray(c_E, dtype=np.float64).T  # (3,) or (3, N)
    c = c[:, None] if c.ndim == 1 else c
    p = Org[n] + X[n] * c[0] + Y[n] * c[1] + Z[n] * c[2]  # (3, N)
    cols = np.concatenate(
        [
            X[:n],
            _cross(X[:n], p - Org[:n]),
            Z[1:],
            _cross(Z[1:], p - Org[1:]),
            _cross(Yt, p - Ot),
            np.broadcast_to(R.T[:, :, None], (3, 3, N)),
            _cross(R.T[:, :, None], p - t[:, None]),
            X[n][None],
            Y[n][None],
            Z[n][None],
        ]
    )  # (P, 3, N)
    return np.ascontiguousarray(p.T), np.ascontiguousarray(cols.transpose(2, 1, 0))
