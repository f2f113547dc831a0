"""Cross-validation, acceptance, re-check and comparison of calibrations."""

import numpy as np
import pytest

from libcal import CellModel
from libcal.frames import make_transform
from libcal.identification import Observations, calibrate_identified
from libcal.planning import physical_poses
from libcal.simulation import measure_centres
from libcal.verification import (
    AcceptanceThresholds,
    compare_calibrations,
    cross_validate,
    evaluate_acceptance,
    holdout_split,
    noise_sigma,
    recheck,
)

NOISE = {"centre_sigma": 0.015, "repeatability": 0.11}


@pytest.fixture(scope="module")
def fitted(paper, paper_poses):
    true, nominal = paper
    q = paper_poses[:80]
    c = measure_centres(true, q, np.random.default_rng(10), **NOISE)
    return Observations(q, c), calibrate_identified(Observations(q, c), nominal)


def test_cross_validation_sees_noise_plus_prediction_error(paper, fitted) -> None:
    obs, res = fitted
    cv = cross_validate(obs, paper[1], np.random.default_rng(0), k=5)
    assert len(cv.folds) == 5 and cv.pooled.n == 80
    # Held-out against measured centres: at least the noise (√3 σ), not wildly more.
    sigma = noise_sigma(res)
    assert np.sqrt(3) * sigma < cv.pooled.rms < 3 * np.sqrt(3) * sigma
    with pytest.raises(ValueError, match="k:"):
        cross_validate(obs, paper[1], np.random.default_rng(0), k=1)


def test_holdout_split_partitions() -> None:
    train, test = holdout_split(40, 0.25, np.random.default_rng(0))
    assert len(test) == 10 and len(np.intersect1d(train, test)) == 0
    assert len(train) + len(test) == 40
    with pytest.raises(ValueError, match="fraction"):
        holdout_split(40, 1.5, np.random.default_rng(0))


def test_acceptance_records_every_check(fitted) -> None:
    _, res = fitted
    ok = evaluate_acceptance(res, AcceptanceThresholds())
    assert ok.accepted and {c.name for c in ok.checks} == {"converged", "residual_rms", "condition_number"}
    strict = evaluate_acceptance(res, AcceptanceThresholds(residual_rms_max=0.001), paper_e=0.2)
    assert not strict.accepted
    assert {c.name for c in strict.failed} == {"residual_rms", "paper_e"}


def test_recheck_detects_a_scanner_shift_and_not_an_unchanged_cell(paper, volume, fitted) -> None:
    true, nominal = paper
    _, res = fitted
    drifted = CellModel(
        true.robot, make_transform(np.eye(3), np.array([0.0, 0.1, 0.0])) @ true.T_S_B, true.c_E
    )
    rng = np.random.default_rng(11)
    alarms = detections = 0
    trials = 60
    pool = physical_poses(nominal, volume, 8 * trials, rng)
    for t in range(trials):
        q = pool[8 * t : 8 * t + 8]
        alarms += recheck(res, q, measure_centres(true, q, rng, **NOISE), sigma=0.034).drift_detected
        detections += recheck(res, q, measure_centres(drifted, q, rng, **NOISE), sigma=0.034).drift_detected
    assert alarms <= 4  # α = 1 %: expect 0.6 of 60
    assert detections >= 0.9 * trials
    with pytest.raises(ValueError, match="alpha"):
        recheck(res, q, nominal.predict_centres(q), alpha=2.0)


def test_comparing_two_runs_of_one_cell_shows_no_significant_change(paper, paper_poses, fitted) -> None:
    true, nominal = paper
    _, a = fitted
    q = paper_poses[:80]
    b = calibrate_identified(
        Observations(q, measure_centres(true, q, np.random.default_rng(12), **NOISE)), nominal
    )
    cmp = compare_calibrations(a, b, paper_poses[80:])
    finite = np.isfinite(cmp.z)
    assert finite.sum() == 27  # modified DH and the tilt β2
    assert np.mean(np.abs(cmp.z[finite]) < 3) > 0.9
    assert cmp.predictions.rms < 0.05
