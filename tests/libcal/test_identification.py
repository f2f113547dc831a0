"""Simulate → perturb → recover for each calibration method, and their clear failures."""

import numpy as np
import pytest

from libcal import CellModel
from libcal.frames import twist_to_transform
from libcal.identification import (
    Observations,
    analyse_identifiability,
    calibrate_identified,
    calibrate_paper,
    calibrate_reference6,
    parameter_groups,
)
from libcal.kinematics import sphere_centre_jacobian
from libcal.planning import uniform_joint_poses
from libcal.simulation import equal_posture_pairs, measure_centres, repeatability_sigma
from libcal.verification import prediction_crb_rms, prediction_figures

EXPECTED_FIXED_IRB = {"a0", "alpha0", "d1", "theta1", "d3", "d6", "theta6"}


def perturbed_prior(nominal: CellModel) -> CellModel:
    """The nominal robot with a T_S_B and c_E some mm and degrees off the truth."""
    return CellModel(
        nominal.robot,
        nominal.T_S_B @ twist_to_transform(np.array([5.0, -3.0, 4.0, 0.02, -0.01, 0.015])),
        nominal.c_E + np.array([2.0, -1.0, 3.0]),
    )


@pytest.mark.parametrize("initial", ["linear", "prior"])
def test_identified_recovers_noise_free_cell_exactly(paper, paper_poses, initial: str) -> None:
    true, nominal = paper
    q, held = paper_poses[:80], paper_poses[80:]
    res = calibrate_identified(
        Observations(q, true.predict_centres(q)), perturbed_prior(nominal), initial=initial
    )
    assert res.converged
    assert set(f.name for f in res.fixed) == EXPECTED_FIXED_IRB
    # 4·6 DH + β2 (the tilt of the parallel axes 2–3) + 6 + 3 = 34 columns, 7 structural redundancies.
    assert len(res.identified) == 27 and res.rank == 27 and "beta2" in res.identified
    figures = prediction_figures(res.model, held, true.predict_centres(held))
    assert figures.max < 1e-8
    assert res.rms < 1e-8


def test_identified_fixes_the_structural_redundancies_with_reasons(paper, paper_poses) -> None:
    true, nominal = paper
    res = calibrate_identified(
        Observations(paper_poses[:80], true.predict_centres(paper_poses[:80])), nominal
    )
    reasons = {f.name: f.reason for f in res.fixed}
    for name in ("a0", "alpha0", "d1", "theta1"):
        assert "T_S_B" in reasons[name]
    for name in ("d6", "theta6"):
        assert "c_E" in reasons[name]
    assert "parallel" in reasons["d3"] and "d2" in reasons["d3"]


def test_identified_on_a_second_robot(ur10, volume) -> None:
    from libcal.planning import physical_poses

    true, nominal = ur10
    q = physical_poses(nominal, volume, 150, np.random.default_rng(9))
    res = calibrate_identified(Observations(q[:80], true.predict_centres(q[:80])), nominal)
    # Three parallel axes (2, 3, 4): two offsets more are unobservable than on the IRB6650S.
    assert {f.name for f in res.fixed} == {
        "a0",
        "alpha0",
        "d1",
        "theta1",
        "d3",
        "d4",
        "d6",
        "theta6",
    }
    # Not 1e-8: the true α errors make the "parallel" axes slightly skew, so the truth's d3, d4
    # errors keep a sub-nanometre observable part that fixing them at nominal cannot absorb.
    assert prediction_figures(res.model, q[80:], true.predict_centres(q[80:])).max < 1e-5


@pytest.mark.slow
def test_identified_with_noise_sits_near_the_cramer_rao_bound(paper, volume) -> None:
    from libcal.planning import physical_poses

    true, nominal = paper
    sigma = float(np.hypot(0.015, repeatability_sigma(0.11)))
    sq, bound = [], []
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        q = physical_poses(nominal, volume, 200, rng)
        fit, held = q[:80], q[80:]
        c = measure_centres(true, fit, rng, centre_sigma=0.015, repeatability=0.11)
        res = calibrate_identified(Observations(fit, c), nominal)
        sq.append(prediction_figures(res.model, held, true.predict_centres(held)).rms ** 2)
        bound.append(prediction_crb_rms(true, fit, sigma, held) ** 2)
    ratio = np.sqrt(np.mean(sq) / np.mean(bound))
    # 12 seeds: the ratio's Monte Carlo spread is about ±6 %; the efficient estimator gives ≈ 1.
    assert 0.8 < ratio < 1.2


@pytest.mark.slow
def test_reported_uncertainty_matches_monte_carlo(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    estimates, stds = [], []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        res = calibrate_identified(Observations(q, measure_centres(true, q, rng, centre_sigma=0.02)), nominal)
        estimates.append(res.delta)
        stds.append(res.std)
    idx = [res.parameter_names.index(n) for n in ("a1", "alpha2", "theta4", "cEz")]
    spread = np.std(np.array(estimates)[:, idx], axis=0, ddof=1)
    reported = np.mean(np.array(stds)[:, idx], axis=0)
    np.testing.assert_allclose(spread, reported, rtol=0.35)


def test_robust_loss_resists_gross_outliers(paper, paper_poses) -> None:
    true, nominal = paper
    q, held = paper_poses[:80], paper_poses[80:]
    rng = np.random.default_rng(3)
    c = measure_centres(true, q, rng, centre_sigma=0.01)
    c[::16] += np.array([2.0, -3.0, 1.5])  # 5 scans with a 4 mm blunder
    plain = calibrate_identified(Observations(q, c), nominal, outlier_rejection=False)
    robust = calibrate_identified(Observations(q, c), nominal, robust="huber", outlier_rejection=False)
    truth = true.predict_centres(held)
    err_plain = prediction_figures(plain.model, held, truth).rms
    err_robust = prediction_figures(robust.model, held, truth).rms
    assert err_robust < 0.5 * err_plain


def test_centre_covariance_weights_are_used(paper, paper_poses) -> None:
    true, nominal = paper
    q, held = paper_poses[:80], paper_poses[80:]
    rng = np.random.default_rng(4)
    sig = np.where(np.arange(80) % 2 == 0, 0.005, 0.2)  # half the scans 40× noisier
    c = true.predict_centres(q) + rng.normal(size=(80, 3)) * sig[:, None]
    cov = np.eye(3) * (sig**2)[:, None, None]
    # Without the covariances the noisy half looks like gross errors to the outlier test.
    unweighted = calibrate_identified(Observations(q, c), nominal, outlier_rejection=False)
    weighted = calibrate_identified(Observations(q, c, centre_cov=cov), nominal)
    assert weighted.outliers == ()
    truth = true.predict_centres(held)
    assert (
        prediction_figures(weighted.model, held, truth).rms
        < 0.6 * prediction_figures(unweighted.model, held, truth).rms
    )


def test_paper_method_reproduces_its_one_step_accuracy(paper) -> None:
    true, nominal = paper
    rng = np.random.default_rng(2024)
    q = uniform_joint_poses(nominal.robot, 200, rng)
    held = uniform_joint_poses(nominal.robot, 300, rng)
    res = calibrate_paper(Observations(q, true.predict_centres(q)), nominal)
    figures = prediction_figures(res.model, held, true.predict_centres(held))
    # One linearised step leaves tens of micrometres (BRIEF: 0.017 mean, 0.04 max; Table III 0.04–0.07).
    assert 0.003 < figures.mean < 0.05 and figures.max < 0.1
    assert res.iterations == 1 and not res.iterated and not res.converged
    assert res.message.startswith("not iterated: one linearised step")
    # Its lists agree with its rank: the directions the pairs do not determine are marked.
    reasons = {f.name: f.reason for f in res.fixed}
    assert set(reasons) == {"a0", "alpha0", "d1", "theta1", "d3", "beta2"}
    assert reasons["beta2"] == "held at the prior: the paper's model has no tilt β (modified DH only)"
    assert all(
        why.startswith("minimum-norm value (AᵀA singular; not an estimate)")
        for nm, why in reasons.items()
        if nm != "beta2"
    )
    assert len(res.identified) == res.rank + 3 == 28
    assert "rank 25 of 30" in res.message


def test_reference6_recovers_a_cell_without_joint_errors(paper) -> None:
    _, nominal = paper
    rng = np.random.default_rng(5)
    pairs = equal_posture_pairs(nominal.robot, 30, rng).reshape(-1, 6)
    obs = Observations(pairs, nominal.predict_centres(pairs), pairs=np.arange(60).reshape(30, 2))
    res = calibrate_reference6(obs, perturbed_prior(nominal))
    np.testing.assert_allclose(res.model.T_S_B, nominal.T_S_B, atol=1e-8)
    np.testing.assert_allclose(res.model.c_E, nominal.c_E, atol=1e-8)
    assert len(res.fixed) == 25  # 24 DH and the tilt β2


def test_reference6_refuses_pairs_of_different_posture(paper) -> None:
    _, nominal = paper
    q = uniform_joint_poses(nominal.robot, 20, np.random.default_rng(6))
    with pytest.raises(ValueError, match="equal flange orientation"):
        calibrate_reference6(Observations(q, nominal.predict_centres(q)), nominal)


def test_too_few_poses_is_a_clear_error(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:5]
    with pytest.raises(ValueError, match="too few"):
        calibrate_identified(Observations(q, true.predict_centres(q)), nominal)
    q = paper_poses[:9]
    with pytest.raises(ValueError, match="equations"):
        calibrate_identified(Observations(q, true.predict_centres(q)), nominal)


def test_poses_of_one_orientation_are_too_little_variety(paper) -> None:
    true, nominal = paper
    rng = np.random.default_rng(7)
    pairs = equal_posture_pairs(nominal.robot, 1, rng, shift_range=(50.0, 50.0))
    from libcal.simulation import equal_posture_partners

    q1 = np.repeat(pairs[:, 0], 40, axis=0)
    q2, ok = equal_posture_partners(nominal.robot, q1, rng, (10.0, 200.0))
    q = q2[ok]
    obs = Observations(q, true.predict_centres(q), pairs=np.arange(len(q) // 2 * 2).reshape(-1, 2))
    with pytest.raises(ValueError, match=r"orientation|variety"):
        calibrate_identified(obs, nominal, initial="prior")


def test_asking_for_an_unidentifiable_parameter_says_why(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    with pytest.raises(ValueError, match=r"cannot identify.*d6"):
        calibrate_identified(Observations(q, true.predict_centres(q)), nominal, estimate=["a1", "d6"])
    with pytest.raises(ValueError, match="unknown parameter"):
        calibrate_identified(Observations(q, true.predict_centres(q)), nominal, fix=["nope"])


def test_fix_and_estimate_restrict_the_solve(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    res = calibrate_identified(Observations(q, true.predict_centres(q)), nominal, fix=["a1", "theta4"])
    assert "a1" not in res.identified and "theta4" not in res.identified
    assert np.isnan(res.std[res.parameter_names.index("a1")])
    only = calibrate_identified(Observations(q, true.predict_centres(q)), nominal, estimate=["a1", "a2"])
    assert {n for n in only.identified if parameter_groups(nominal)[n] == "dh"} == {"a1", "a2"}


def test_identifiability_prefers_the_given_pivot_order() -> None:
    J = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 1.0], [1.0, 2.0, 1.0]])
    groups = {"x": "base", "y": "dh", "z": "dh"}
    out = analyse_identifiability(J, ["x", "y", "z"], groups, preference=[1, 0, 2])
    assert [f.name for f in out.fixed] == ["x"] and out.rank == 2


def test_jacobian_null_space_is_the_structural_one(paper, paper_poses) -> None:
    true, _ = paper
    _, J = sphere_centre_jacobian(true.robot, paper_poses[:80], true.T_S_B, true.c_E)
    A = J.reshape(-1, len(true.parameter_names()))
    assert A.shape[1] == 34  # 24 DH, β2, 6 of T_S_B, 3 of c_E
    sv = np.linalg.svd(A / np.linalg.norm(A, axis=0), compute_uv=False)
    assert np.sum(sv > 1e-7 * sv[0]) == 27
