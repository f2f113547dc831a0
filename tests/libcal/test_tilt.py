"""Hayati tilts β on parallel axes (issue 13, build item 3): model, Jacobian, files, IK, recovery.

The truths tilt axis 3 of the IRB6650S about the perpendicular of the 2–3 common normal (β2) and
axis 4 of the UR10 (β3; its axes 2, 3, 4 are parallel). The reference forward kinematics is
written here from the elementary transforms, independently of libcal's closed form.
"""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel, MeasurementVolume, RobotModel
from libcal.export import correct_targets
from libcal.identification import Observations, calibrate_identified
from libcal.kinematics import (
    branch_ids,
    forward_kinematics,
    has_spherical_wrist_layout,
    inverse_kinematics_in_branch,
    sphere_centre_jacobian,
)
from libcal.planning import physical_poses, uniform_joint_poses
from libcal.robots import load_robot
from libcal.simulation import measure_centres, paper_cell, repeatability_sigma, ur10_cell
from libcal.verification import prediction_crb_rms, prediction_figures
from schemas.robot import RobotSpec

#: The tilts of the truths: (cell, 0-based row, angle °) — row r joins axes r and r + 1.
TILTS = {"irb": (2, 0.03), "ur10": (3, 0.04)}


def _elementary(kind: str, v: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(v), np.sin(v)
    if kind == "tx":
        T[0, 3] = v
    elif kind == "tz":
        T[2, 3] = v
    elif kind == "rx":
        T[1:3, 1:3] = [[c, -s], [s, c]]
    elif kind == "ry":
        T[0, 0], T[0, 2], T[2, 0], T[2, 2] = c, s, -s, c
    elif kind == "rz":
        T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def _reference_fk(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """Tx(a) Rx(α) Ry(β) Tz(d) Rz(θ) per row, multiplied out here."""
    T = np.eye(4)
    theta = robot.direction * q + robot.theta_offset
    for i in range(robot.n_joints):
        for kind, v in (
            ("tx", robot.a[i]),
            ("rx", robot.alpha[i]),
            ("ry", robot.beta[i]),
            ("tz", robot.d[i]),
            ("rz", theta[i]),
        ):
            T = T @ _elementary(kind, v)
    return T


def _tilted(cell: CellModel, row: int, degrees: float) -> CellModel:
    beta = np.zeros(cell.robot.n_joints)
    beta[row] = np.deg2rad(degrees)
    return CellModel(cell.robot.with_tilts(beta), cell.T_S_B, cell.c_E)


@pytest.fixture(scope="module")
def cells() -> dict[str, tuple[CellModel, CellModel]]:
    """``name → (tilted truth, nominal)`` for the IRB6650S and the UR10."""
    irb_true, irb_nominal = paper_cell()
    ur_true, ur_nominal = ur10_cell(np.random.default_rng(5))
    out = {"irb": (irb_true, irb_nominal), "ur10": (ur_true, ur_nominal)}
    return {k: (_tilted(true, *TILTS[k]), nominal) for k, (true, nominal) in out.items()}


def test_tilt_rows_are_the_parallel_pairs() -> None:
    assert load_robot("abb-irb6650s").tilt_rows == (2,)
    ur = load_robot("ur10")
    assert ur.tilt_rows == (2, 3)
    assert ur.kinematic_parameter_names()[-2:] == ["beta2", "beta3"]
    assert CellModel(ur, np.eye(4), np.zeros(3)).parameter_names()[24:27] == ["beta2", "beta3", "dBx"]


@pytest.mark.parametrize("name", ["irb", "ur10"])
def test_forward_kinematics_with_tilt_matches_the_elementary_product(cells, name: str) -> None:
    robot = cells[name][0].robot
    for q in uniform_joint_poses(robot, 5, np.random.default_rng(1)):
        np.testing.assert_allclose(forward_kinematics(robot, q)[0], _reference_fk(robot, q), atol=1e-9)


@pytest.mark.parametrize("name", ["irb", "ur10"])
def test_tilt_columns_of_the_jacobian_match_finite_differences(cells, name: str) -> None:
    true = cells[name][0]
    q = uniform_joint_poses(true.robot, 6, np.random.default_rng(2))
    _, J = sphere_centre_jacobian(true.robot, q, true.T_S_B, true.c_E)
    names = true.parameter_names()
    assert J.shape == (6, 3, len(names))
    h = 1e-6
    for j, nm in enumerate(names):
        step = np.zeros(len(names))
        step[j] = h
        fd = (true.updated(step).predict_centres(q) - true.updated(-step).predict_centres(q)) / (2 * h)
        scale = 1e-4 * max(1.0, float(np.abs(J[:, :, j]).max()))
        np.testing.assert_allclose(J[:, :, j], fd, atol=scale, err_msg=nm)
    # Where the axes are exactly parallel (the nominal, where the analysis is made) the β column is
    # independent of every other; at a truth whose α has an error, the axes meet far away and only
    # d of the pair (held) could mimic β — with d left out β is independent again.
    q = uniform_joint_poses(true.robot, 40, np.random.default_rng(3))
    beta_name, d_name = f"beta{TILTS[name][0]}", f"d{TILTS[name][0] + 1}"
    for model, drop in ((cells[name][1], [beta_name]), (true, [beta_name, d_name])):
        A = sphere_centre_jacobian(model.robot, q, model.T_S_B, model.c_E)[1].reshape(-1, len(names))
        A = A / np.linalg.norm(A, axis=0)
        others = np.delete(A, [names.index(nm) for nm in drop], axis=1)
        col = A[:, names.index(beta_name)]
        assert np.linalg.norm(col - others @ np.linalg.lstsq(others, col, rcond=None)[0]) > 0.1


def test_robot_file_carries_beta_where_set_and_old_files_stay_valid(cells) -> None:
    robot = cells["irb"][0].robot
    data = robot.to_dict()
    assert [("beta_rad" in row) for row in data["rows"]] == [False, False, True, False, False, False]
    back = RobotModel.from_dict(RobotSpec.model_validate(data).model_dump(mode="json"))
    np.testing.assert_array_equal(back.beta, robot.beta)
    assert back.tilt_rows == robot.tilt_rows
    old = load_robot("abb-irb6650s").to_dict()
    assert all("beta_rad" not in row for row in old["rows"])
    assert RobotSpec.model_validate(old).rows[2].beta_rad == 0.0


def test_a_tilt_where_no_axes_meet_is_refused_naming_the_row() -> None:
    data = load_robot("abb-irb6650s").to_dict()
    data["rows"][0]["beta_rad"] = 1e-3
    with pytest.raises(ValueError, match=r"beta: row 1 has a tilt 0\.001 rad but is not a tilt row"):
        RobotModel.from_dict(data)
    data["rows"][0]["beta_rad"] = "tilted"
    with pytest.raises(ValueError, match=r"rows\[0\]\.beta_rad: not a finite number"):
        RobotModel.from_dict(data)
    z, limits = np.zeros(2), np.array([[-1.0, 1.0], [-1.0, 1.0]])
    with pytest.raises(ValueError, match=r"tilt_rows: \(0,\) must be distinct rows 1\.\.1"):
        RobotModel(name="x", a=z, alpha=z, d=z, theta_offset=z, joint_limits=limits, tilt_rows=(0,))


def test_a_tilted_model_leaves_the_closed_form_and_is_solved_numerically(cells) -> None:
    true, nominal = cells["irb"]
    assert has_spherical_wrist_layout(nominal.robot) and not has_spherical_wrist_layout(true.robot)
    q = uniform_joint_poses(nominal.robot, 20, np.random.default_rng(4))
    T = forward_kinematics(true.robot, q)
    sol = inverse_kinematics_in_branch(
        true.robot, T, branch_ids(true.robot, q), nominal=nominal.robot, q_ref=q
    )
    assert sol.converged.mean() > 0.9
    np.testing.assert_allclose(
        forward_kinematics(true.robot, sol.q[sol.converged]), T[sol.converged], atol=1e-6
    )


@pytest.mark.parametrize("name", ["irb", "ur10"])
def test_ideal_data_recover_the_tilt_exactly_and_mdh_alone_cannot(cells, name: str) -> None:
    true, nominal = cells[name]
    row, _ = TILTS[name]
    q = physical_poses(nominal, MeasurementVolume(), 180, np.random.default_rng(11))
    fit, held = q[:80], q[80:]
    truth = true.predict_centres(held)
    obs = Observations(fit, true.predict_centres(fit))
    with_beta = calibrate_identified(obs, nominal)
    mdh = calibrate_identified(obs, nominal, fix=[f"beta{r}" for r in nominal.robot.tilt_rows])
    assert f"beta{row}" in with_beta.identified
    assert prediction_figures(with_beta.model, held, truth).rms <= 1e-9
    # the tilt itself to 0.01 %: the held d of the pair differs from the truth's, so the equivalent
    # parameter set the fit lands on differs from the truth at second order
    np.testing.assert_allclose(with_beta.model.robot.beta[row], true.robot.beta[row], rtol=1e-4)
    assert prediction_figures(mdh.model, held, truth).rms > 1e-6  # a systematic error remains
    # d of the tilted pair stays redundant: it acts along the offset nearer the base
    reasons = {f.name: f.reason for f in with_beta.fixed}
    expected = {"irb": {"d3"}, "ur10": {"d3", "d4"}}[name]
    for nm in expected:
        assert reasons[nm].startswith("acts along the same direction as d2")
    assert not any(nm.startswith("beta") for nm in reasons)


@pytest.mark.slow
def test_noisy_data_with_tilt_reach_the_bound(cells) -> None:
    volume = MeasurementVolume()
    sigma_c, rp = 0.015, 0.11
    sigma = float(np.hypot(sigma_c, repeatability_sigma(rp)))
    for name in ("irb", "ur10"):
        true, nominal = cells[name]
        pool = physical_poses(nominal, volume, 350, np.random.default_rng(21))
        held = pool[250:]
        truth = true.predict_centres(held)
        sq, bound = [], []
        for seed in range(10):
            rng = np.random.default_rng(900 + seed)
            q = pool[rng.choice(250, 80, replace=False)]
            c = measure_centres(true, q, rng, centre_sigma=sigma_c, repeatability=rp)
            res = calibrate_identified(Observations(q, c), nominal)
            sq.append(prediction_figures(res.model, held, truth).rms ** 2)
            bound.append(prediction_crb_rms(true, q, sigma, held) ** 2)
        ratio = float(np.sqrt(np.mean(sq) / np.mean(bound)))
        assert ratio <= 1.15, (name, ratio)


def test_corrected_targets_land_on_a_tilted_robot(cells) -> None:
    true, nominal = cells["irb"]
    q = uniform_joint_poses(nominal.robot, 100, np.random.default_rng(8))
    desired = forward_kinematics(nominal.robot, q)
    out = correct_targets(true.robot, nominal.robot, desired, q_near=q)
    assert out.reachable.mean() > 0.95
    reached = forward_kinematics(true.robot, out.q[out.reachable])
    assert np.linalg.norm(reached[:, :3, 3] - desired[out.reachable, :3, 3], axis=1).max() < 0.01


def test_the_bound_counts_the_tilt_columns(cells) -> None:
    true, nominal = cells["ur10"]
    q = physical_poses(nominal, MeasurementVolume(), 120, np.random.default_rng(13))
    without = [nm for nm in true.parameter_names() if not nm.startswith("beta")]
    full = prediction_crb_rms(true, q[:80], 0.03, q[80:])
    mdh = prediction_crb_rms(true, q[:80], 0.03, q[80:], estimated=without)
    assert full > mdh * 1.001  # two more unknowns (β2, β3) raise the bound
