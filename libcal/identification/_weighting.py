"""Per-pose centre covariance: scanner noise plus the robot's joint noise through the Jacobian.

A pose's measured centre scatters by ``Σ_k = σ_s² I + σ_q² G_k`` with ``G_k = J_q,k J_q,kᵀ``:
``σ_s`` (mm per axis) the scanner's (and any other isotropic) noise, ``σ_q`` (rad per joint) the
robot's repeatability as joint noise, ``J_q,k = ∂c_S/∂q`` (3 × n) at the pose. On a short arm the
second term varies from pose to pose by a factor of several, so equal weights are not optimal.

When the two σ are not given they are estimated from the residuals by variance-component
estimation (Förstner 1979; Koch, *Parameter Estimation and Hypothesis Testing in Linear Models*,
§3.6): with ``W = Σ⁻¹``, residuals ``r`` and ``Q_r = Σ − J C Jᵀ`` (C = (JᵀWJ)⁻¹) their covariance,
each component ``Σ_i`` is rescaled by ``λ_i = rᵀ W Σ_i W r / tr(W Σ_i W Q_r)``, whose expectation
is 1 when the components are right; iterated to a fixed point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray

#: Rounds of variance-component estimation, and the relative change at which they stop (1 %:
#: the efficiency of a weighted fit is flat near the right weights).
VCE_ROUNDS, VCE_TOLERANCE = 50, 1e-2
#: A component below this share of the total scatter no longer changes the weights.
NEGLIGIBLE = 1e-3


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
    return np.asarray(np.einsum("nij,nkj->nik", J_q, J_q))


def centre_covariance(G: FloatArray, s2_scanner: float, s2_joint: float) -> FloatArray:
    """``Σ_k = σ_s² I + σ_q² G_k`` ``(N, 3, 3)`` mm², with a floor so it stays positive definite."""
    floor = 1e-12 * max(s2_scanner + s2_joint * float(np.mean(np.trace(G, axis1=1, axis2=2))), 1e-300)
    return np.asarray((s2_scanner + floor) * np.eye(3) + s2_joint * G)


def estimate_components(
    r0: FloatArray,
    J: FloatArray,
    G: FloatArray,
    s2_scanner: float,
    s2_joint: float,
    *,
    scanner_free: bool = True,
    joint_free: bool = True,
) -> tuple[float, float, int]:
    """Variance-component estimation at one linearisation: ``(σ_s², σ_q², rounds)``.

    ``r0`` (N, 3) are the residuals at a model, ``J`` (N, 3, p) the free columns there, ``G``
    (N, 3, 3) the joint Gram blocks. Each round solves the weighted linear problem
    ``δ = (JᵀWJ)⁻¹JᵀW r0`` (the weighted fit to first order, without re-evaluating the
    kinematics), takes ``r = r0 − Jδ`` and rescales the free components by their ``λ`` until
    every ``λ`` is within :data:`VCE_TOLERANCE` of 1, or one component has shrunk below
    :data:`NEGLIGIBLE` of the total (its multiplicative update only creeps towards 0), or after
    :data:`VCE_ROUNDS`.

    Every ``Σ_k = σ_s² I + σ_q² G_k`` is diagonal in the eigenbasis ``V_k`` of ``G_k``, so the
    rounds run there (``J̃_k = V_kᵀ J_k``, ``r̃_k = V_kᵀ r_k``): ``W`` is a weight per row,
    ``λ_i = Σ ω² s_i r̃² / Σ s_i (ω − ω² h)`` with ``s_i`` the component's diagonal (``σ_s²`` or
    ``σ_q² γ``; its scale cancels) and ``h`` the rows' ``J̃ C J̃ᵀ``, ``C = (J̃ᵀ ω J̃)⁻¹`` — the same
    algebra as ``rᵀWΣ_iWr / tr(WΣ_iW Q_r)`` with no 3 × 3 inverses and one weighted Gram a round.
    """
    p = J.shape[2]
    gamma, V = np.linalg.eigh(G)
    Jt = np.einsum("nji,njp->nip", V, J).reshape(-1, p)
    rt0 = np.einsum("nji,nj->ni", V, r0).reshape(-1)
    gamma = gamma.reshape(-1)
    mean_trace = float(np.mean(np.trace(G, axis1=1, axis2=2)))
    rounds = 0
    for rounds in range(1, VCE_ROUNDS + 1):  # noqa: B007 — the count is returned
        floor = 1e-12 * max(s2_scanner + s2_joint * mean_trace, 1e-300)
        omega = 1.0 / (s2_scanner + floor + s2_joint * gamma)
        C = np.linalg.inv(Jt.T @ (Jt * omega[:, None]))
        rt = rt0 - Jt @ (C @ (Jt.T @ (omega * rt0)))
        w2r2 = (omega * rt) ** 2
        # ω − ω²h per row: the diagonal of W Q_r W in the eigenbasis.
        wq = omega - omega * omega * np.einsum("ip,ip->i", Jt @ C, Jt)
        lam_s = float(w2r2.sum()) / max(float(wq.sum()), 1e-300) if scanner_free else 1.0
        lam_q = float(gamma @ w2r2) / max(float(gamma @ wq), 1e-300) if joint_free else 1.0
        s2_scanner, s2_joint = s2_scanner * lam_s, s2_joint * lam_q
        share_q = s2_joint * mean_trace / 3
        negligible = min(share_q, s2_scanner) < NEGLIGIBLE * (share_q + s2_scanner)
        if max(abs(lam_s - 1.0), abs(lam_q - 1.0)) < VCE_TOLERANCE or negligible:
            break
    return s2_scanner, s2_joint, rounds
