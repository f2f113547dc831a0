"""Figures that say what they are: the bound reported, honest `converged`, σ̂² vs χ², the real refusal."""

import numpy as np
import pytest

from libcal.identification import Observations, calibrate_identified, calibrate_paper, calibrate_reference6
from libcal.kinematics import sphere_centre_jacobian
from libcal.simulation import (
    equal_posture_pairs,
    equal_posture_partners,
    measure_centres,
    repeatability_sigma,
)
from libcal.verification import (
    AcceptanceThresholds,
    evaluate_acceptance,
    prediction_crb_rms,
    prediction_figures,
)

SIGMA_C, RP = 0.015, 0.11


def one_orientation(nominal, true) -> np.ndarray:
    """40 poses of a single flange orientation (translations only)."""
    rng = np.random.default_rng(7)
    pairs = equal_posture_pairs(nominal.robot, 1, rng, shift_range=(50.0, 50.0))
    q2, ok = equal_posture_partners(nominal.robot, np.repeat(pairs[:, 0], 40, axis=0), rng, (10.0, 200.0))
    return q2[ok]


def test_one_orientation_is_refused_for_what_it_is(paper) -> None:
    true, nominal = paper
    q = one_orientation(nominal, true)
    obs = Observations(q, true.predict_centres(q))
    for call in (lambda: calibrate_identified(obs, nominal), lambda: calibrate_paper(obs, nominal)):
        with pytest.raises(ValueError, match=r"^poses: too little orientation variety") as err:
            call()
        assert "pairs:" not in str(err.value) and "rank-deficient" not in str(err.value)
    paired = Observations(q, obs.centres_S, pairs=np.arange(len(q) // 2 * 2).reshape(-1, 2))
    with pytest.raises(ValueError, match=r"^pairs: too little orientation variety — eq. \(23\)"):
        calibrate_paper(paired, nominal)


@pytest.mark.slow
def test_the_result_reports_the_bound_for_its_poses(paper, volume) -> None:
    from libcal.planning import physical_poses

    true, nominal = paper
    sigma = float(np.hypot(SIGMA_C, repeatability_sigma(RP)))
    expected, bound, achieved = [], [], []
    for seed in range(10):
        rng = np.random.default_rng(40 + seed)
        q = physical_poses(nominal, volume, 80, rng)
        held = physical_poses(nominal, volume, 100, rng)
        res = calibrate_identified(
            Observations(q, measure_centres(true, q, rng, centre_sigma=SIGMA_C, repeatability=RP)), nominal
        )
        expected.append(res.expected_holdout_rms**2)
        bound.append(prediction_crb_rms(true, q, sigma, q) ** 2)
        achieved.append(prediction_figures(res.model, held, true.predict_centres(held)).rms ** 2)
        assert (
            f"expected held-out RMS (Cramér–Rao, these poses) {res.expected_holdout_rms:.4f} mm"
            in res.message
        )
    # σ̂ from the residuals and J at the estimate: the bound at the truth within a few per cent.
    assert np.sqrt(np.mean(expected) / np.mean(bound)) == pytest.approx(1.0, abs=0.06)
    assert np.sqrt(np.mean(achieved) / np.mean(expected)) == pytest.approx(1.0, abs=0.25)


def test_noise_figure_is_named_by_what_was_given(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    c = measure_centres(true, q, np.random.default_rng(1), centre_sigma=0.03)
    plain = calibrate_identified(Observations(q, c), nominal, weighting="none")
    assert "chi" not in plain.message and "χ²" not in plain.message.split(";")[1]
    assert "σ̂²" in plain.message and "mm²" in plain.message and not plain.noise_known
    assert plain.sigma2 == pytest.approx(0.03**2, rel=0.3) and plain.noise is None
    cov = np.broadcast_to(np.eye(3) * 0.03**2, (80, 3, 3))
    given = calibrate_identified(Observations(q, c, centre_cov=cov), nominal)
    assert "χ²/dof" in given.message and given.noise_known and given.sigma2 == pytest.approx(1.0, rel=0.3)
    assert "σ̂²" not in given.message and given.noise is None
    estimated = calibrate_identified(Observations(q, c), nominal)
    assert "χ²/dof" in estimated.message and "estimated from the residuals (VCE)" in estimated.message
    noise = estimated.noise
    assert noise is not None and noise.scanner_sigma is not None and noise.joint_sigma is not None
    # The two components are split by how the scatter varies over the poses; their total per
    # axis, averaged over the poses, is the scatter the equal-weight fit sees.
    J_q = sphere_centre_jacobian(true.robot, q, true.T_S_B, true.c_E)[1][:, :, 18:24]
    total = noise.scanner_sigma**2 + noise.joint_sigma**2 * np.mean(np.sum(J_q**2, axis=(1, 2))) / 3
    assert np.sqrt(total) == pytest.approx(np.sqrt(plain.sigma2), rel=0.05)


def test_one_step_methods_say_they_did_not_iterate_and_acceptance_still_judges_them(
    paper, paper_poses
) -> None:
    true, nominal = paper
    rng = np.random.default_rng(5)
    q6 = equal_posture_pairs(nominal.robot, 30, rng).reshape(-1, 6)
    ref6 = calibrate_reference6(
        Observations(q6, true.predict_centres(q6), pairs=np.arange(60).reshape(30, 2)), nominal
    )
    assert not ref6.iterated and not ref6.converged and ref6.message.startswith("not iterated: closed form")
    verdict = evaluate_acceptance(ref6, AcceptanceThresholds())
    assert "converged" not in {c.name for c in verdict.checks}
    assert not verdict.accepted and "residual_rms" in {
        c.name for c in verdict.failed
    }  # the nominal robot's error
    q = paper_poses[:80]
    ours = calibrate_identified(Observations(q, true.predict_centres(q)), nominal)
    assert ours.iterated and "converged" in {
        c.name for c in evaluate_acceptance(ours, AcceptanceThresholds()).checks
    }
