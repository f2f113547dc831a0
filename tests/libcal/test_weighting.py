"""Per-pose weights from the robot's joint noise, the components estimated when not given."""

import numpy as np
import pytest

from libcal.identification import CentreNoise, Observations, calibrate_identified
from libcal.kinematics import sphere_centre_jacobian
from libcal.planning import physical_poses
from libcal.simulation import measure_centres
from libcal.verification import prediction_crb_rms, prediction_figures

SCANNER, JOINT = 0.01, 4e-5  # mm per axis; rad per joint (UR10-class repeatability ≈ ±0.1 mm)


def true_covariance(true, q: np.ndarray) -> np.ndarray:
    """Σ_k of the simulated noise, written out from the centre's joint Jacobian (θ columns)."""
    n = true.robot.n_joints
    J_q = sphere_centre_jacobian(true.robot, q, true.T_S_B, true.c_E)[1][:, :, 3 * n : 4 * n]
    return SCANNER**2 * np.eye(3) + JOINT**2 * np.einsum("nij,nkj->nik", J_q, J_q)


@pytest.mark.slow
def test_repeatability_dominated_noise_weighted_reaches_the_bound(ur10, volume) -> None:
    true, nominal = ur10
    pool = physical_poses(nominal, volume, 500, np.random.default_rng(1))
    held = pool[400:]
    truth = true.predict_centres(held)
    weighted, known, unweighted, bound = [], [], [], []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        q = pool[rng.choice(400, 80, replace=False)]
        obs = Observations(q, measure_centres(true, q, rng, centre_sigma=SCANNER, joint_sigma=JOINT))
        w = calibrate_identified(obs, nominal)
        u = calibrate_identified(obs, nominal, weighting="none")
        k = calibrate_identified(obs, nominal, noise=CentreNoise(SCANNER, JOINT))
        weighted.append(prediction_figures(w.model, held, truth).rms ** 2)
        unweighted.append(prediction_figures(u.model, held, truth).rms ** 2)
        known.append(prediction_figures(k.model, held, truth).rms ** 2)
        bound.append(prediction_crb_rms(true, q, 0.0, held, centre_cov=true_covariance(true, q)) ** 2)
        assert w.noise is not None and w.noise.joint_sigma == pytest.approx(JOINT, rel=0.35)
    ratio_w = np.sqrt(np.mean(weighted) / np.mean(bound))
    ratio_u = np.sqrt(np.mean(unweighted) / np.mean(bound))
    # Estimated components do as well as the true ones (the efficient, weighted estimator); the
    # ratio to the bound carries ±2 % of Monte Carlo scatter at 20 seeds.
    assert np.sqrt(np.mean(weighted) / np.mean(known)) <= 1.01
    assert ratio_w <= 1.05 and ratio_u > 1.05 * ratio_w


def test_known_components_are_used_as_given(ur10, volume) -> None:
    true, nominal = ur10
    q = physical_poses(nominal, volume, 80, np.random.default_rng(3))
    obs = Observations(
        q, measure_centres(true, q, np.random.default_rng(4), centre_sigma=SCANNER, joint_sigma=JOINT)
    )
    res = calibrate_identified(obs, nominal, noise=CentreNoise(SCANNER, JOINT))
    assert res.noise == CentreNoise(SCANNER, JOINT) and res.noise_known
    assert "given: σ_s 0.0100 mm, σ_q 40.00 µrad" in res.message
    half = calibrate_identified(obs, nominal, noise=CentreNoise(scanner_sigma=SCANNER))
    assert half.noise is not None and half.noise.scanner_sigma == SCANNER
    assert "estimated from the residuals (VCE)" in half.message


def test_bad_noise_components_are_refused() -> None:
    with pytest.raises(ValueError, match=r"joint_sigma: must be a finite σ ≥ 0"):
        CentreNoise(0.01, -1e-5)
    with pytest.raises(ValueError, match="both zero"):
        CentreNoise(0.0, 0.0)


def test_noise_free_data_is_not_weighted(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    res = calibrate_identified(Observations(q, true.predict_centres(q)), nominal)
    assert res.noise is None and res.rms < 1e-8


def test_noise_with_a_given_covariance_or_no_weighting_is_refused(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:40]
    cov = np.broadcast_to(np.eye(3) * 1e-4, (40, 3, 3))
    with pytest.raises(ValueError, match=r"^noise: .*centre_cov \(give one or the other\)"):
        calibrate_identified(
            Observations(q, true.predict_centres(q), centre_cov=cov), nominal, noise=CentreNoise(0.01)
        )
    with pytest.raises(ValueError, match=r"^noise: .*weighting='none'"):
        calibrate_identified(
            Observations(q, true.predict_centres(q)), nominal, noise=CentreNoise(0.01), weighting="none"
        )
    with pytest.raises(ValueError, match=r"^weighting: unknown 'robot'"):
        calibrate_identified(Observations(q, true.predict_centres(q)), nominal, weighting="robot")  # type: ignore[arg-type]
