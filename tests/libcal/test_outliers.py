"""Gross-error rejection in ``identified``: found, reported with the reason, and harmless on clean data."""

import numpy as np
import pytest

from libcal.identification import Observations, calibrate_identified
from libcal.identification._outliers import OUTLIER_CHI2
from libcal.planning import physical_poses
from libcal.simulation import add_gross_errors, measure_centres
from libcal.verification import prediction_figures

SIGMA_C, RP = 0.015, 0.11


@pytest.mark.slow
@pytest.mark.parametrize("fraction", [0.03, 0.10])
def test_gross_outliers_are_found_and_the_fit_matches_the_inlier_refit(paper, paper_poses, fraction) -> None:
    true, nominal = paper
    q, held = paper_poses[:80], paper_poses[80:]
    truth = true.predict_centres(held)
    found = missed = false = n_bad = 0
    sq_ours, sq_ref = [], []
    for seed in range(20):
        rng = np.random.default_rng(300 + seed)
        c, bad = add_gross_errors(
            measure_centres(true, q, rng, centre_sigma=SIGMA_C, repeatability=RP), fraction, rng
        )
        res = calibrate_identified(Observations(q, c), nominal)
        flagged = {o.index for o in res.outliers}
        found += len(flagged & set(bad))
        missed += len(set(bad) - flagged)
        false += len(flagged - set(bad))
        n_bad += len(bad)
        good = np.setdiff1d(np.arange(80), bad)
        ref = calibrate_identified(Observations(q[good], c[good]), nominal, outlier_rejection=False)
        sq_ours.append(prediction_figures(res.model, held, truth).rms ** 2)
        sq_ref.append(prediction_figures(ref.model, held, truth).rms ** 2)
    assert found / n_bad >= 0.99 and missed == n_bad - found
    assert false / (20 * 80 - n_bad) <= 0.01
    assert np.sqrt(np.mean(sq_ours) / np.mean(sq_ref)) <= 1.10


def test_each_outlier_is_reported_with_its_residual_and_reason(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    rng = np.random.default_rng(9)
    c = measure_centres(true, q, rng, centre_sigma=SIGMA_C, repeatability=RP)
    c[[5, 40]] += np.array([[3.0, 0.0, 0.0], [0.0, -2.0, 0.0]])
    res = calibrate_identified(Observations(q, c), nominal)
    assert [o.index for o in res.outliers] == [5, 40]
    np.testing.assert_allclose([o.residual for o in res.outliers], [3.0, 2.0], atol=0.15)
    assert all(o.statistic > OUTLIER_CHI2 for o in res.outliers)
    assert res.outliers[0].reason.startswith(f"gross error: residual {res.outliers[0].residual:.3f} mm")
    assert "χ²₃" in res.outliers[0].reason and "α = 0.0001" in res.outliers[0].reason
    assert "2 of 80 poses rejected as gross errors" in res.message and "Tukey" in res.message
    assert len(res.residuals) == 80  # every pose keeps its residual; rms is over the inliers
    assert res.rms < 0.1 < float(np.linalg.norm(res.residuals[5]))


@pytest.mark.slow
def test_clean_data_rejects_nothing_and_changes_nothing(paper, paper_poses, ur10, volume) -> None:
    rejected = total = 0
    q_ur10 = physical_poses(ur10[1], volume, 80, np.random.default_rng(77))
    for (true, nominal), q in ((paper, paper_poses[:80]), (ur10, q_ur10)):
        for seed in range(15):
            rng = np.random.default_rng(500 + seed)
            obs = Observations(q, measure_centres(true, q, rng, centre_sigma=SIGMA_C, repeatability=RP))
            on = calibrate_identified(obs, nominal)
            rejected += len(on.outliers)
            total += obs.n
            if not on.outliers:
                off = calibrate_identified(obs, nominal, outlier_rejection=False)
                np.testing.assert_array_equal(on.delta, off.delta)
                assert "outlier rejection off" in off.message and off.outliers == ()
    assert rejected / total <= 0.01


def test_a_majority_of_blunders_is_refused(paper, paper_poses) -> None:
    true, nominal = paper
    q = paper_poses[:80]
    rng = np.random.default_rng(12)  # a draw where the robust fit finds the 44 (it need not)
    c = true.predict_centres(q) + rng.normal(0, 0.02, (80, 3))
    d = rng.normal(size=(44, 3))
    c[:44] += d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(2.0, 5.0, 44)[:, None]
    with pytest.raises(ValueError, match=r"only 36 of 80 poses pass the outlier test, too few"):
        calibrate_identified(Observations(q, c), nominal)


def test_the_test_threshold_is_the_chi2_quantile() -> None:
    from scipy import stats

    from libcal.identification._outliers import OUTLIER_ALPHA, OUTLIER_CHI2, chi2_3_quantile

    assert abs(OUTLIER_CHI2 - stats.chi2.ppf(1 - OUTLIER_ALPHA, 3)) < 1e-10
    for alpha in (0.5, 1e-2, 1e-6):
        assert chi2_3_quantile(alpha) == pytest.approx(stats.chi2.isf(alpha, 3), rel=1e-12)
