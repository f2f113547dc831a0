"""Per-pose centre covariance: scanner noise plus the robot's joint noise through the Jacobian.

A pose's measured centre scatters by ``Σ_k = σ_s² I + σ_q² G_k`` with ``G_k = J_q,k J_q,kᵀ``:
``σ_s`` (mm per axis) the scanner's (and any other isotropic) noise, ``σ_q`` (rad per joint) the
robot's repeatability as joint noise, ``J_q,k = ∂c_S/∂q`` (3 × n) at the pose. On a short arm the
second term varies from pose to pose by a factor of several, so equal weights are not optimal.

When the two σ are not given they are estimated from the residuals by variance-component
estimation (Förstner 1979; Koch, *Parameter Estimation and Hypothesis Testing in Linear Models*,
§3.6): with ``W = Σ⁻¹``, residuals ``r`` and ``Q_r = Σ − J C Jᵀ`` (C = (JᵀWJ)⁻¹) their covariance,
the components ``θ = (σ_s², σ_q²)`` solve the REML equations ``rᵀ W S_i W r = tr(P S_i)``
(``S_i`` the component's structure, ``P = W − W J C Jᵀ W``, ``Pr0 = Wr``) — Förstner's ``λ_i = 1``.
Förstner's rescaling ``θ_i ← θ_i λ_i`` reaches them at a linear rate that tends to 1 when a
component tends to 0 (it only creeps), so here each round is a step on the REML likelihood:
Fisher scoring ``F θ = q`` with ``q_i = rᵀ W S_i W r`` and ``F_ij = tr(P S_i P S_j)`` (as
``tr(P S_i) = Σ_j F_ij θ_j``) while far off, Newton (observed information) once near, under
``θ ≥ 0``: a component whose step goes negative is held at
0 and the other solved alone, and released again when its unconstrained step turns positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from libcal._validation import FloatArray

#: Rounds of variance-component estimation, and the change of a component (as a share of the
#: total scatter) at which they stop: scoring then Newton converges in a few rounds, so the stopping
#: rule can be tight enough that the estimate is the likelihood's optimum, not the iteration's.
VCE_ROUNDS, VCE_TOLERANCE = 50, 1e-9
#: The change (share of the total scatter) of the last round under which a round is a Newton step.
NEWTON_NEAR = 0.1
#: The component names, in the order of :class:`ComponentEstimate`'s variances.
COMPONENTS = ("scanner", "joint")


@dataclass(frozen=True)
class CentreNoise:
    """The two noise components of a measured centre (None: estimate it from the residuals).

    Attributes
    ----------
    scanner_sigma : mm per axis in {S}, isotropic (the scanner's fit noise, and any other).
    joint_sigma : rad per joint, the robot's repeatability as joint-angle noise.
    """

    scanner_sigma: float | None = None
    joint_sigma: float | None = None

    def __post_init__(self) -> None:
        for name in ("scanner_sigma", "joint_sigma"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be a finite σ ≥ 0 (mm or rad), got {value!r}")
        if self.scanner_sigma == 0 and self.joint_sigma == 0:
            raise ValueError("scanner_sigma, joint_sigma: both zero leave no covariance to weight by")

    @property
    def known(self) -> bool:
        """Both components given."""
        return self.scanner_sigma is not None and self.joint_sigma is not None


def joint_gram(J_q: FloatArray) -> FloatArray:
    """``G_k = J_q,k J_q,kᵀ`` ``(N, 3, 3)`` mm²/rad² from the joint Jacobian ``(N, 3, n)``."""
    return np.asarray(J_q @ J_q.transpose(0, 2, 1))


def centre_covariance(G: FloatArray, s2_scanner: float, s2_joint: float) -> FloatArray:
    """``Σ_k = σ_s² I + σ_q² G_k`` ``(N, 3, 3)`` mm², with a floor so it stays positive definite."""
    floor = 1e-12 * max(s2_scanner + s2_joint * float(np.mean(np.trace(G, axis1=1, axis2=2))), 1e-300)
    return np.asarray((s2_scanner + floor) * np.eye(3) + s2_joint * G)


@dataclass(frozen=True)
class ComponentEstimate:
    """The variance components estimated from the residuals, and how the estimation ended.

    Attributes
    ----------
    s2_scanner : σ_s², mm² per axis in {S}.
    s2_joint : σ_q², rad² per joint.
    rounds : rounds run (each one weighted fit to first order and one REML step).
    converged : whether the components stopped changing (by :data:`VCE_TOLERANCE` of the total
        scatter) within :data:`VCE_ROUNDS`.
    held_at_zero : the components (``"scanner"``, ``"joint"``) held at 0 by ``θ ≥ 0``: the
        likelihood's optimum is on that bound (the residuals show no such scatter).
    """

    s2_scanner: float
    s2_joint: float
    rounds: int
    converged: bool
    held_at_zero: tuple[str, ...] = ()

    @property
    def note(self) -> str:
        """How the estimation ended, in words."""
        how = (
            f"converged in {self.rounds} rounds"
            if self.converged
            else f"NOT converged in {self.rounds} rounds"
        )
        held = "".join(f", {name} component held at 0" for name in self.held_at_zero)
        return f"VCE {how}{held}"


def _reml_system(
    Jt: FloatArray, rt0: FloatArray, gamma: FloatArray, theta: FloatArray, floor: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(q, F, Q)`` of one round in the eigenbasis (rows ``3N``, diagonal ``W``).

    ``q_i = rᵀ W S_i W r = Σ ω² s_i r̃²``; ``F_ij = tr(P S_i P S_j) = Σ ω² s_i s_j − 2 Σ ω³ s_i s_j h
    + tr(C A_i C A_j)`` with ``s = (1, γ)``, ``h`` the rows' ``J̃ C J̃ᵀ``, ``A_i = J̃ᵀ diag(ω² s_i) J̃``;
    ``Q_ij = rᵀ W S_i P S_j W r`` (``u_i = s_i ω r̃``, ``P u = ω u − ω J̃ C J̃ᵀ ω u``).
    """
    omega = 1.0 / (theta[0] + floor + theta[1] * gamma)
    C = np.linalg.inv(Jt.T @ (Jt * omega[:, None]))
    JC = Jt @ C
    rt = rt0 - JC @ (Jt.T @ (omega * rt0))
    h = np.einsum("ip,ip->i", JC, Jt)
    S = np.stack([np.ones_like(gamma), gamma])
    w2 = omega * omega
    q = S @ (w2 * rt * rt)
    M = [C @ (Jt.T @ (Jt * (w2 * s)[:, None])) for s in S]
    u = S * (omega * rt)
    Pu = omega * (u - (JC @ (Jt.T @ (omega * u).T)).T)
    F = np.empty((2, 2))
    for i in range(2):
        for j in range(i, 2):
            row = S[i] * S[j]
            F[i, j] = F[j, i] = row @ w2 - 2 * row @ (w2 * omega * h) + np.einsum("ab,ba->", M[i], M[j])
    return q, F, u @ Pu.T


def _newton_step(
    gradient: FloatArray, information: FloatArray, theta: FloatArray, free: NDArray[np.bool_]
) -> FloatArray:
    """The next ``θ ≥ 0`` from the quadratic model ``g·d − ½ dᵀ I d`` over the free components.

    A component whose step would go below 0 is put at 0 (its step ``−θ_i``) and the others are
    solved again with it there.
    """
    active, zeroed = free.copy(), np.zeros_like(free)
    while True:
        d = np.where(zeroed, -theta, 0.0)
        idx = np.flatnonzero(active)
        if idx.size:
            rhs = gradient[idx] - information[np.ix_(idx, ~active)] @ d[~active]
            d[idx] = np.linalg.solve(information[np.ix_(idx, idx)], rhs)
        new = np.where(zeroed, 0.0, theta + d)
        negative = active & (new < 0)
        if not negative.any():
            return new
        zeroed |= negative
        active &= ~negative


def estimate_components(
    r0: FloatArray,
    J: FloatArray,
    G: FloatArray,
    s2_scanner: float,
    s2_joint: float,
    *,
    scanner_free: bool = True,
    joint_free: bool = True,
) -> ComponentEstimate:
    """Variance-component estimation (REML: Fisher scoring, then Newton) at one linearisation.

    ``r0`` (N, 3) are the residuals at a model (mm, {S}), ``J`` (N, 3, p) the free columns there,
    ``G`` (N, 3, 3) the joint Gram blocks (mm²/rad²), ``s2_scanner`` (mm²) and ``s2_joint`` (rad²)
    the start (and the value of a component not free). Each round linearises the weighted fit
    (``δ = (JᵀWJ)⁻¹JᵀW r0``, without re-evaluating the kinematics) and takes one step on the
    free components under ``θ ≥ 0`` (module docstring; typically 3–7 rounds), until no component changes
    by more than :data:`VCE_TOLERANCE` of the total scatter ``σ_s² + σ_q² tr(G)/3``, or after
    :data:`VCE_ROUNDS`.

    Every ``Σ_k = σ_s² I + σ_q² G_k`` is diagonal in the eigenbasis ``V_k`` of ``G_k``, so the
    rounds run there (``J̃_k = V_kᵀ J_k``, ``r̃_k = V_kᵀ r_k``): ``W`` is a weight per row and the
    component structures are ``S_s = I``, ``S_q = diag(γ)`` — no 3 × 3 inverses.
    """
    p = J.shape[2]
    gamma, V = np.linalg.eigh(G)
    Vt = V.transpose(0, 2, 1)
    Jt = (Vt @ J).reshape(-1, p)
    rt0 = (Vt @ r0[:, :, None]).reshape(-1)
    gamma = gamma.reshape(-1)
    mean_share = float(np.mean(np.trace(G, axis1=1, axis2=2))) / 3
    free = np.array([scanner_free, joint_free])
    theta = np.array([s2_scanner, s2_joint], dtype=float)
    scale = np.array([1.0, mean_share])
    rounds, converged, change = 0, not free.any(), np.inf
    while not converged and rounds < VCE_ROUNDS:
        rounds += 1
        total = max(float(scale @ theta), 1e-300)
        q, F, Q = _reml_system(Jt, rt0, gamma, theta, 1e-12 * total)
        # REML: score ½(q − Fθ) (as tr(P S_i) = (Fθ)_i), expected information ½F, observed Q − ½F.
        gradient, observed = (q - F @ theta) / 2, Q - F / 2
        # Newton once near the optimum (last change under NEWTON_NEAR, observed information
        # positive definite), Fisher scoring before: far off, Newton can jump to a bound.
        newton = change <= NEWTON_NEAR and bool(np.all(np.linalg.eigvalsh(observed[np.ix_(free, free)]) > 0))
        new = _newton_step(gradient, observed if newton else F / 2, theta, free)
        change = float(np.max(np.abs(new - theta) * scale)) / total
        converged, theta = change <= VCE_TOLERANCE, new
    held = tuple(name for name, f, t in zip(COMPONENTS, free, theta, strict=True) if f and t == 0)
    return ComponentEstimate(float(theta[0]), float(theta[1]), rounds, converged, held)
