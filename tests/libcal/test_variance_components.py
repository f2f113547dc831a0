"""Variance-component estimation (issue 16, item 5): the REML optimum in a few rounds, θ ≥ 0.

The data are simulated here, independently of libcal: a linear model with random design blocks
``J_k`` (3 × p), random joint Jacobians ``J_q,k`` (3 × 6) of a spread of scales, and centre noise
drawn from ``Σ_k = σ_s² I + σ_q² J_q,k J_q,kᵀ`` by its Cholesky factor. The checks use the dense
3N × 3N matrices (``P = W − W J C Jᵀ W``), not the estimator's per-pose eigenbasis.
"""

import numpy as np
import pytest

import libcal.identification._weighting as weighting
from libcal.identification import Observations, calibrate_identified
from libcal.identification._weighting import estimate_components
from libcal.simulation import measure_centres

N, P_COLS = 120, 9
S2_SCANNER, S2_JOINT = 0.01**2, (4e-5) ** 2  # mm²; rad²


def simulate(rng: np.random.Generator, s2_scanner: float, s2_joint: float):
    """(r0, J, G): residuals of a perturbed linear model, its design, the joint Gram blocks."""
    J = rng.normal(0.0, 1.0, size=(N, 3, P_COLS))
    J_q = rng.normal(0.0, 1.0, size=(N, 3, 6)) * rng.uniform(100.0, 900.0, size=(N, 1, 1))  # mm/rad
    G = np.einsum("nij,nkj->nik", J_q, J_q)
    cov = s2_scanner * np.eye(3) + s2_joint * G
    noise = np.einsum("nij,nj->ni", np.linalg.cholesky(cov), rng.normal(size=(N, 3)))
    delta = rng.normal(0.0, 0.5, size=P_COLS)  # the model's error, which the fit takes out
    return noise + J @ delta, J, G


def dense_reml(r0: np.ndarray, J: np.ndarray, G: np.ndarray, theta: np.ndarray):
    """``(score, F)``: ``rᵀPS_iPr − tr(PS_i)`` and ``tr(PS_iPS_j)`` from the dense 3N matrices."""
    n = 3 * N
    S = [np.eye(n), np.zeros((n, n))]
    for k in range(N):
        S[1][3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = G[k]
    Sigma = theta[0] * S[0] + theta[1] * S[1] + 1e-14 * np.eye(n)
    W = np.linalg.inv(Sigma)
    A = J.reshape(n, -1)
    Pm = W - W @ A @ np.linalg.solve(A.T @ W @ A, A.T @ W)
    r = r0.reshape(n)
    score = np.array([r @ Pm @ Si @ Pm @ r - np.trace(Pm @ Si) for Si in S])
    F = np.array([[np.trace(Pm @ Si @ Pm @ Sj) for Sj in S] for Si in S])
    return score, F


@pytest.mark.parametrize("seed", range(4))
def test_known_components_are_recovered_within_their_spread(seed: int) -> None:
    rng = np.random.default_rng(seed)
    r0, J, G = simulate(rng, S2_SCANNER, S2_JOINT)
    est = estimate_components(r0, J, G, 9 * S2_SCANNER, S2_JOINT / 20)  # a start far off
    assert est.converged and est.rounds <= 10 and est.held_at_zero == ()
    theta = np.array([est.s2_scanner, est.s2_joint])
    score, F = dense_reml(r0, J, G, theta)
    # The REML equations hold at the estimate: the score is 0 against its spread √(2 F_ii).
    assert np.all(np.abs(score) <= 1e-6 * np.sqrt(2 * np.diag(F))), score
    # Recovered within 4 σ of the REML estimate's spread, σ² = diag(2 F⁻¹) at the truth.
    spread = np.sqrt(np.diag(2 * np.linalg.inv(dense_reml(r0, J, G, np.array([S2_SCANNER, S2_JOINT]))[1])))
    z = (theta - [S2_SCANNER, S2_JOINT]) / spread
    assert np.all(np.abs(z) < 4), z


def test_a_component_that_is_truly_zero_is_held_at_zero_and_reported() -> None:
    held = 0
    for seed in range(6):
        r0, J, G = simulate(np.random.default_rng(100 + seed), S2_SCANNER, 0.0)
        est = estimate_components(r0, J, G, S2_SCANNER / 2, S2_JOINT)
        assert est.converged and est.rounds <= 10
        _, F = dense_reml(r0, J, G, np.array([S2_SCANNER, 0.0]))
        spread = np.sqrt(np.diag(2 * np.linalg.inv(F)))
        assert est.s2_joint < 4 * spread[1] and abs(est.s2_scanner - S2_SCANNER) < 4 * spread[0]
        if est.held_at_zero:
            held += 1
            assert est.held_at_zero == ("joint",) and est.s2_joint == 0.0
            assert "joint component held at 0" in est.note and "converged in" in est.note
            # On the bound the likelihood would rise only by going negative: the score is ≤ 0.
            score, _ = dense_reml(r0, J, G, np.array([est.s2_scanner, 0.0]))
            assert score[1] <= 1e-6 * np.sqrt(2 * F[1, 1])
    assert held >= 2  # about half the seeds put the unconstrained optimum below 0


def test_a_given_component_stays_as_given() -> None:
    r0, J, G = simulate(np.random.default_rng(7), S2_SCANNER, S2_JOINT)
    est = estimate_components(r0, J, G, S2_SCANNER / 3, S2_JOINT, joint_free=False)
    assert est.s2_joint == S2_JOINT and est.converged and est.held_at_zero == ()
    score, F = dense_reml(r0, J, G, np.array([est.s2_scanner, est.s2_joint]))
    assert abs(score[0]) <= 1e-6 * np.sqrt(2 * F[0, 0])
    # Twice the joint noise given explains more than all the scatter: the scanner's is held at 0,
    # where its score is ≤ 0 (the likelihood would rise only below 0).
    over = estimate_components(r0, J, G, S2_SCANNER, 2 * S2_JOINT, joint_free=False)
    assert over.converged and over.held_at_zero == ("scanner",) and over.s2_scanner == 0.0
    score, F = dense_reml(r0, J, G, np.array([0.0, 2 * S2_JOINT]))
    assert score[0] < 0


def test_the_round_cap_is_reported_as_not_converged(monkeypatch: pytest.MonkeyPatch) -> None:
    r0, J, G = simulate(np.random.default_rng(8), S2_SCANNER, S2_JOINT)
    monkeypatch.setattr(weighting, "VCE_ROUNDS", 1)
    est = estimate_components(r0, J, G, 9 * S2_SCANNER, S2_JOINT / 20)
    assert est.rounds == 1 and not est.converged and "NOT converged in 1 rounds" in est.note


def test_calibration_reports_the_estimation(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    obs = Observations(q, measure_centres(true, q, np.random.default_rng(11), centre_sigma=0.015))
    res = calibrate_identified(obs, nominal)
    est = res.noise_estimate
    assert est is not None and est.converged and est.rounds <= 10
    assert res.noise is not None and res.noise.scanner_sigma == pytest.approx(0.015, rel=0.15)
    assert f"VCE converged in {est.rounds} rounds" in res.message
    assert (est.held_at_zero == ("joint",)) == ("joint component held at 0" in res.message)
