"""Rigid transforms in the project's notation: ``T_a_b`` (4×4) maps coordinates in frame b into a.

All lengths in mm, angles in rad. Functions broadcast over leading batch dimensions.
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray


def skew(v: FloatArray) -> FloatArray:
    """Skew-symmetric matrices ``(..., 3, 3)`` with ``skew(v) @ w == cross(v, w)``; ``v`` is (..., 3)."""
    v = np.asarray(v, dtype=np.float64)
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def rotvec_to_matrix(rotvec: FloatArray) -> FloatArray:
    """Rodrigues' formula: rotation vectors ``(..., 3)`` in rad → rotation matrices ``(..., 3, 3)``."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    theta = np.linalg.norm(rotvec, axis=-1)[..., None, None]
    K = skew(rotvec)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return np.asarray(np.eye(3) + a * K + b * (K @ K), dtype=np.float64)


def matrix_to_rotvec(R: FloatArray) -> FloatArray:
    """Rotation matrices ``(..., 3, 3)`` → rotation vectors ``(..., 3)`` in rad (angle in [0, π]).

    Through the unit quaternion by Shepperd's method (J. Guidance Control 1(3), 1978: the
    largest of w², x², y², z² chooses the formula, so it holds at every angle, π included), in
    numpy alone: scipy's ``Rotation`` costs half a second to import for one call per fit.
    """
    R = np.asarray(R, dtype=np.float64)
    m = R.reshape(-1, 3, 3)
    r00, r11, r22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    d10, d02, d21 = m[:, 1, 0] - m[:, 0, 1], m[:, 0, 2] - m[:, 2, 0], m[:, 2, 1] - m[:, 1, 2]
    s10, s02, s21 = m[:, 1, 0] + m[:, 0, 1], m[:, 0, 2] + m[:, 2, 0], m[:, 2, 1] + m[:, 1, 2]
    # 4·(w², x², y², z²) − 1 and, for each, the quaternion times 4·(that component).
    big = np.stack([r00 + r11 + r22, r00 - r11 - r22, r11 - r00 - r22, r22 - r00 - r11], axis=1)
    k = np.argmax(big, axis=1)
    lead = 1.0 + big[np.arange(len(m)), k]
    candidates = np.stack(
        [
            np.stack([d21, d02, d10, lead], axis=1),
            np.stack([lead, s10, s02, d21], axis=1),
            np.stack([s10, lead, s21, d02], axis=1),
            np.stack([s02, s21, lead, d10], axis=1),
        ],
        axis=1,
    )
    q = candidates[np.arange(len(m)), k]  # (x, y, z, w), each ∝ the quaternion
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, 3:] < 0.0, -1.0, 1.0)
    n = np.linalg.norm(q[:, :3], axis=1)
    angle = 2.0 * np.arctan2(n, q[:, 3])
    # angle / n → 2 / w as n → 0 (w → 1): no division by a vanishing sine.
    scale = np.where(n > 1e-12, angle / np.where(n > 1e-12, n, 1.0), 2.0 / q[:, 3])
    return np.asarray(q[:, :3] * scale[:, None], dtype=np.float64).reshape((*R.shape[:-2], 3))


def make_transform(R: FloatArray, t: FloatArray) -> FloatArray:
    """Homogeneous transforms ``(..., 4, 4)`` from rotations ``(..., 3, 3)`` and translations ``(..., 3)``.

    Translations in mm.
    """
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    shape = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros((*shape, 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert(T: FloatArray) -> FloatArray:
    """Inverse of rigid transforms ``(..., 4, 4)``: ``invert(T_a_b) == T_b_a``."""
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    return make_transform(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def transform_points(T: FloatArray, p: FloatArray) -> FloatArray:
    """Apply ``T_a_b`` ``(..., 4, 4)`` to points ``p_b`` ``(..., 3)`` → ``p_a`` ``(..., 3)``."""
    return (T[..., :3, :3] @ np.asarray(p)[..., None])[..., 0] + T[..., :3, 3]


def twist_to_transform(twist: FloatArray) -> FloatArray:
    """First-order-exact rigid motion from a twist ``(..., 6)`` = (translation mm, rotation vector rad).

    The rotation is Rodrigues' exponential of the rotation vector and the translation is taken as
    given (the SE(3) exponential's left Jacobian is omitted: for the small corrections this is used
    for, it is a re-parametrisation, not an approximation of the model).
    """
    twist = np.asarray(twist, dtype=np.float64)
    return make_transform(rotvec_to_matrix(twist[..., 3:]), twist[..., :3])


def nearest_rotation(M: FloatArray) -> FloatArray:
    """The rotation closest to ``M`` ``(..., 3, 3)`` in the Frobenius norm (SVD, det = +1).

    Used instead of Gram–Schmidt because Gram–Schmidt keeps the first column exactly and pushes all
    of the noise into the later ones, so its result depends on column order and is not the
    least-squares projection onto SO(3); the SVD projection treats all columns alike.
    """
    U, _, Vt = np.linalg.svd(M)
    D = np.ones(M.shape[:-1])
    D[..., -1] = np.sign(np.linalg.det(U @ Vt))
    return np.asarray((U * D[..., None, :]) @ Vt, dtype=np.float64)


def rot_x(angle: FloatArray) -> FloatArray:
    """Rotations about x, ``(..., 3, 3)`` from angles ``(...)`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape((*np.shape(c), 3, 3))


def rot_y(angle: FloatArray) -> FloatArray:
    """Rotations about y, ``(..., 3, 3)`` from angles ``(...)`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape((*np.shape(c), 3, 3))


def rot_z(angle: FloatArray) -> FloatArray:
    """Rotations about z, ``(..., 3, 3)`` from angles ``(...)`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape((*np.shape(c), 3, 3))


def euler_xyz_deg_to_matrix(angles_deg: FloatArray) -> FloatArray:
    """Fixed-axis X-Y-Z angles in degrees ``(..., 3)`` → ``Rz @ Ry @ Rx`` ``(..., 3, 3)``."""
    a = np.deg2rad(np.asarray(angles_deg, dtype=np.float64))
    return rot_z(a[..., 2]) @ rot_y(a[..., 1]) @ rot_x(a[..., 0])
