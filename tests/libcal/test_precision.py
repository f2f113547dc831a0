"""σ predicted before moving, against the spread of real calibrations; the poor-pose warning;
the generic set-up of a robot no built-in cell knows; set-ups the robot cannot use."""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel, RobotModel
from libcal.identification import Observations, calibrate_identified, predict_precision, sigma_warnings
from libcal.planning import CellSetup, generic_setup, physical_poses, scanner_looking_at
from libcal.simulation import random_dh_errors

PI = np.pi

#: A KUKA KR210-class arm typed here (modified DH, mm / rad, the project's row layout): shoulder
#: offset 350, upper arm 1150, forearm 1000 with a 41 mm step, wrist 215 mm — no built-in robot.
KR210_LIKE = {
    "name": "test-kr210-like",
    "convention": "modified-dh",
    "rows": [
        {
            "a_mm": 0.0,
            "alpha_rad": 0.0,
            "d_mm": 675.0,
            "theta_offset_rad": 0.0,
            "q_min_rad": -3.2,
            "q_max_rad": 3.2,
        },
        {
            "a_mm": 350.0,
            "alpha_rad": -PI / 2,
            "d_mm": 0.0,
            "theta_offset_rad": -PI / 2,
            "q_min_rad": -0.8,
            "q_max_rad": 2.4,
        },
        {
            "a_mm": 1150.0,
            "alpha_rad": 0.0,
            "d_mm": 0.0,
            "theta_offset_rad": 0.0,
            "q_min_rad": -3.0,
            "q_max_rad": 1.2,
        },
        {
            "a_mm": -41.0,
            "alpha_rad": -PI / 2,
            "d_mm": 1000.0,
            "theta_offset_rad": PI,
            "q_min_rad": -5.2,
            "q_max_rad": 5.2,
        },
        {
            "a_mm": 0.0,
            "alpha_rad": -PI / 2,
            "d_mm": 0.0,
            "theta_offset_rad": 0.0,
            "q_min_rad": -2.0,
            "q_max_rad": 2.0,
        },
        {
            "a_mm": 0.0,
            "alpha_rad": PI / 2,
            "d_mm": 215.0,
            "theta_offset_rad": 0.0,
            "q_min_rad": -6.0,
            "q_max_rad": 6.0,
        },
    ],
}


@pytest.fixture(scope="module")
def kr() -> RobotModel:
    return RobotModel.from_dict(KR210_LIKE)


@pytest.fixture(scope="module")
def kr_cell(kr: RobotModel) -> tuple[CellSetup, CellModel, np.ndarray]:
    setup = generic_setup(kr)
    nominal = setup.cell(kr)
    return setup, nominal, physical_poses(nominal, setup.volume, 40, np.random.default_rng(7))


def test_generic_setup_looks_back_at_a_reachable_point(kr: RobotModel, kr_cell) -> None:
    setup, nominal, q = kr_cell
    T_B_S = np.linalg.inv(setup.T_S_B)
    # The scanner is in front of the robot (+x of the base) and looks back along -x.
    np.testing.assert_allclose(T_B_S[:3, 2], [-1.0, 0.0, 0.0], atol=1e-12)
    assert T_B_S[0, 3] > 1000.0 and abs(T_B_S[1, 3]) < 1e-9
    # The image's "down" is the base's -z.
    np.testing.assert_allclose(T_B_S[:3, 1], [0.0, 0.0, -1.0], atol=1e-12)
    # Every pose found shows the sphere inside the volume (checked by hand: centre = T_S_B·FK·c_E).
    c_S = nominal.predict_centres(q)
    depth = c_S[:, 2]
    assert ((depth > setup.volume.near) & (depth < setup.volume.far)).all()
    np.testing.assert_allclose(setup.c_E, [10.0, -10.0, 150.0])


def test_scanner_looking_at_puts_the_target_on_the_viewing_axis() -> None:
    s, t = np.array([1000.0, 200.0, 500.0]), np.array([600.0, -100.0, 300.0])
    T_S_B = scanner_looking_at(s, t)
    p = T_S_B[:3, :3] @ t + T_S_B[:3, 3]
    np.testing.assert_allclose(p, [0.0, 0.0, np.linalg.norm(t - s)], atol=1e-9)
    R = T_S_B[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="look-at: the scanner"):
        scanner_looking_at(s, s + 0.1)


@pytest.mark.slow
def test_predicted_sigma_matches_the_spread_of_calibrations(kr: RobotModel, kr_cell) -> None:
    # Thirty calibrations of the same poses, each with its own noise, against a true cell with
    # random DH errors: the spread of each estimate is what the Fisher information predicts.
    _, nominal, q = kr_cell
    sigma = 0.03
    rng = np.random.default_rng(11)
    true = CellModel(kr.with_errors(random_dh_errors(kr, rng)), nominal.T_S_B, nominal.c_E)
    clean = true.predict_centres(q)
    predicted = predict_precision(nominal, q, sigma)
    estimates = []
    for _ in range(30):
        result = calibrate_identified(Observations(q, clean + rng.normal(0.0, sigma, clean.shape)), nominal)
        assert result.converged and result.identified == predicted.names
        estimates.append(result.delta)
    spread = np.std(np.array(estimates), axis=0, ddof=1)
    names = nominal.parameter_names()
    largest = np.argsort(predicted.std)[::-1][:4]
    for k in largest:
        measured = spread[names.index(predicted.names[k])]
        assert measured == pytest.approx(predicted.std[k], rel=0.30), predicted.names[k]


def test_poses_that_barely_turn_joint_6_leave_a5_undetermined(ur10) -> None:
    _, nominal = ur10
    rng = np.random.default_rng(3)
    q = physical_poses(nominal, generic_setup(nominal.robot).volume, 40, rng)
    varied = predict_precision(nominal, q, 0.034)
    assert not sigma_warnings(varied.names, varied.std, 1.0, 2e-3)
    pinned = q.copy()
    pinned[:, 5] = 0.4 + rng.uniform(-0.1, 0.1, len(q))  # the wrist flange turned by ±6° only
    poor = predict_precision(nominal, pinned, 0.034)
    warnings = sigma_warnings(poor.names, poor.std, 1.0, 2e-3)
    assert "a5" in [w.name for w in warnings]
    a5 = next(w for w in warnings if w.name == "a5")
    assert a5.std > 1.0 and a5.limit == 1.0 and not a5.angle


def test_sigma_warnings_refuses_bad_limits_and_skips_what_was_not_estimated() -> None:
    assert sigma_warnings(["a1", "theta2"], np.array([np.nan, 0.01]), 0.5, 1e-3)[0].name == "theta2"
    with pytest.raises(ValueError, match="max_length, max_angle: must be positive"):
        sigma_warnings(["a1"], np.array([0.1]), 0.0, 1e-3)
    with pytest.raises(ValueError, match=r"std: expected shape \(2,\)"):
        sigma_warnings(["a1", "d2"], np.array([0.1]), 0.5, 1e-3)


def test_a_scanner_looking_away_is_refused_not_searched_forever(kr: RobotModel) -> None:
    away = CellSetup(
        scanner_looking_at(np.array([2500.0, 0.0, 700.0]), np.array([4000.0, 0.0, 700.0])),
        np.array([0.0, 0.0, 150.0]),
    )
    with pytest.raises(
        ValueError, match=r"set-up: 0 of \d+ sphere positions .* reachable by test-kr210-like"
    ):
        physical_poses(away.cell(kr), away.volume, 40, np.random.default_rng(0))
