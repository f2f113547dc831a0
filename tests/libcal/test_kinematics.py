"""Forward kinematics against an independent product of elementary transforms; Jacobians vs FD."""

import numpy as np
import pytest

from libcal import CellModel, forward_kinematics, load_robot
from libcal.frames import twist_to_transform
from libcal.kinematics import (
    RobotModel,
    flange_geometric_jacobian,
    flange_twist_jacobian,
    link_frames,
    solve_ik,
    sphere_centre_jacobian,
)
from libcal.planning import uniform_joint_poses


def elementary(kind: str, value: float) -> np.ndarray:
    """One elementary 4×4 transform, written out by hand."""
    T = np.eye(4)
    c, s = np.cos(value), np.sin(value)
    if kind == "tx":
        T[0, 3] = value
    elif kind == "tz":
        T[2, 3] = value
    elif kind == "rx":
        T[1:3, 1:3] = [[c, -s], [s, c]]
    elif kind == "rz":
        T[0:2, 0:2] = [[c, -s], [s, c]]
    return T


def reference_fk(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for i in range(robot.n_joints):
        for kind, value in (
            ("tx", robot.a[i]),
            ("rx", robot.alpha[i]),
            ("tz", robot.d[i]),
            ("rz", q[i] + robot.theta_offset[i]),
        ):
            T = T @ elementary(kind, value)
    return T


@pytest.mark.parametrize("name", ["abb-irb6650s", "ur10"])
def test_forward_kinematics_matches_independent_product(name: str) -> None:
    robot = load_robot(name)
    q = uniform_joint_poses(robot, 25, np.random.default_rng(1))
    T = forward_kinematics(robot, q)
    for k in range(len(q)):
        np.testing.assert_allclose(T[k], reference_fk(robot, q[k]), atol=1e-9)


def test_irb6650s_home_pose_is_the_datasheet_one() -> None:
    T = forward_kinematics(load_robot("abb-irb6650s"), np.zeros(6))[0]
    # Flange 600 + 200 + 1592 mm out, 630 + 1280 + 200 mm up, tool z along +x, x pointing down.
    np.testing.assert_allclose(T[:3, 3], [2392.0, 0.0, 2110.0], atol=1e-9)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(T[:3, 0], [0.0, 0.0, -1.0], atol=1e-12)


@pytest.mark.parametrize("cell_name", ["paper", "ur10"])
def test_sphere_centre_jacobian_matches_finite_differences(cell_name: str, request) -> None:
    true, _ = request.getfixturevalue(cell_name)
    q = uniform_joint_poses(true.robot, 6, np.random.default_rng(2))
    c, J = sphere_centre_jacobian(true.robot, q, true.T_S_B, true.c_E)
    np.testing.assert_allclose(c, true.predict_centres(q), atol=1e-9)
    h = 1e-6
    for k in range(J.shape[2]):
        step = np.zeros(J.shape[2])
        step[k] = h
        plus = true.updated(step).predict_centres(q)
        minus = true.updated(-step).predict_centres(q)
        np.testing.assert_allclose(
            (plus - minus) / (2 * h),
            J[:, :, k],
            atol=1e-5,
            rtol=1e-6,
            err_msg=true.parameter_names()[k],
        )


def test_flange_twist_jacobian_moves_every_flange_point_as_fd(paper) -> None:
    true, _ = paper
    robot = true.robot
    q = uniform_joint_poses(robot, 4, np.random.default_rng(3))
    G = flange_twist_jacobian(link_frames(robot, q))
    p_E = np.array([10.0, -20.0, 300.0])
    h = 1e-6
    for k in range(4 * robot.n_joints):
        d = np.zeros(4 * robot.n_joints)
        d[k] = h
        T_p = forward_kinematics(robot.with_errors(d), q)
        T_m = forward_kinematics(robot.with_errors(-d), q)
        fd = ((T_p - T_m)[:, :3, :3] @ p_E + (T_p - T_m)[:, :3, 3]) / (2 * h)
        p_B = forward_kinematics(robot, q)[:, :3, :3] @ p_E + forward_kinematics(robot, q)[:, :3, 3]
        predicted = G[:, :3, k] + np.cross(G[:, 3:, k], p_B)
        np.testing.assert_allclose(fd, predicted, atol=1e-5)


def test_geometric_jacobian_matches_finite_differences(ur10) -> None:
    robot = ur10[0].robot
    q = uniform_joint_poses(robot, 3, np.random.default_rng(4))
    J = flange_geometric_jacobian(link_frames(robot, q))
    h = 1e-7
    for i in range(robot.n_joints):
        dq = np.zeros(robot.n_joints)
        dq[i] = h
        fd = (forward_kinematics(robot, q + dq)[:, :3, 3] - forward_kinematics(robot, q - dq)[:, :3, 3]) / (
            2 * h
        )
        np.testing.assert_allclose(fd, J[:, :3, i], atol=1e-5)


@pytest.mark.parametrize("name", ["abb-irb6650s", "ur10"])
def test_inverse_kinematics_recovers_reachable_poses(name: str) -> None:
    robot = load_robot(name)
    rng = np.random.default_rng(6)
    q = uniform_joint_poses(robot, 50, rng)
    seeds = np.clip(q + rng.normal(0, 0.05, q.shape), robot.joint_limits[:, 0], robot.joint_limits[:, 1])
    sol = solve_ik(robot, forward_kinematics(robot, q), seeds)
    assert sol.converged.mean() > 0.8
    T = forward_kinematics(robot, sol.q[sol.converged])
    np.testing.assert_allclose(T, forward_kinematics(robot, q)[sol.converged], atol=1e-5)


def test_updated_model_composes_base_twist_on_the_right(paper) -> None:
    true, _ = paper
    names = true.parameter_names()
    k = names.index("dBx")
    step = np.zeros(len(names))
    step[k : k + 6] = [1.0, -2.0, 0.5, 1e-3, 2e-3, -1e-3]
    moved = true.updated(step)
    np.testing.assert_allclose(moved.T_S_B, true.T_S_B @ twist_to_transform(step[k : k + 6]), atol=1e-12)
    with pytest.raises(ValueError, match="step"):
        true.updated(np.zeros(33))
    assert isinstance(moved, CellModel)


def test_robot_model_rejects_bad_rows_naming_the_field() -> None:
    data = load_robot("ur10").to_dict()
    assert RobotModel.from_dict(data).to_dict() == data
    del data["rows"][2]["d_mm"]
    with pytest.raises(ValueError, match=r"rows\[2\]\.d_mm"):
        RobotModel.from_dict(data)
    with pytest.raises(ValueError, match="convention"):
        RobotModel.from_dict({"convention": "standard-dh", "rows": []})


def test_analytic_ik_finds_every_branch_exactly() -> None:
    from libcal.kinematics import analytic_ik

    robot = load_robot("abb-irb6650s")
    q = uniform_joint_poses(robot, 300, np.random.default_rng(8))
    T = forward_kinematics(robot, q)
    Q, valid = analytic_ik(robot, T)
    for k in range(Q.shape[1]):
        Tk = forward_kinematics(robot, Q[:, k])
        np.testing.assert_allclose(Tk[valid[:, k]], T[valid[:, k]], atol=1e-7)
    wrapped = np.angle(np.exp(1j * (Q - q[:, None, :])))
    assert (np.abs(wrapped).max(axis=2).min(axis=1) < 1e-7).all()  # the original is among them


def test_analytic_ik_refuses_other_layouts() -> None:
    from libcal.kinematics import analytic_ik, has_spherical_wrist_layout

    assert not has_spherical_wrist_layout(load_robot("ur10"))
    with pytest.raises(ValueError, match="spherical-wrist"):
        analytic_ik(load_robot("ur10"), np.eye(4))


def test_inverse_kinematics_on_a_calibrated_model_corrects_targets(paper) -> None:
    from libcal.kinematics import inverse_kinematics

    true, nominal = paper
    q = uniform_joint_poses(nominal.robot, 400, np.random.default_rng(9))
    T = forward_kinematics(nominal.robot, q)
    sol = inverse_kinematics(true.robot, T, nominal=nominal.robot, q_near=q)
    assert sol.converged.mean() > 0.97
    err = np.linalg.norm(forward_kinematics(true.robot, sol.q)[:, :3, 3] - T[:, :3, 3], axis=1)
    assert err[sol.converged].max() < 1e-3
    with pytest.raises(ValueError, match="q_near"):
        inverse_kinematics(load_robot("ur10"), T[:2])


def test_sphere_centre_jacobian_of_points_per_pose_on_a_tilted_robot_with_reversed_joints() -> None:
    """The one-pass chain (issue 16) against the 4 × 4 product of libcal.kinematics._forward and
    finite differences: joints counted against z (KUKA's −1), a Hayati tilt, a point per pose."""
    base = load_robot("abb-irb6650s")
    robot = RobotModel(
        name="reversed",
        a=base.a,
        alpha=base.alpha,
        d=base.d,
        theta_offset=base.theta_offset,
        joint_limits=base.joint_limits,
        direction=np.array([-1.0, 1.0, 1.0, -1.0, 1.0, -1.0]),
        beta=np.array([0.0, 0.0, 2e-3, 0.0, 0.0, 0.0]),
    )
    rng = np.random.default_rng(4)
    q = uniform_joint_poses(robot, 7, rng)
    points = rng.normal(0.0, 150.0, (7, 3))
    T_S_B = twist_to_transform(np.array([1500.0, -300.0, 800.0, 0.3, -0.2, 2.0]))
    cell = CellModel(robot, T_S_B, np.zeros(3))

    def centres(model: CellModel) -> np.ndarray:
        T = model.T_S_B @ forward_kinematics(model.robot, q)
        return np.einsum("nij,nj->ni", T[:, :3, :3], points) + T[:, :3, 3]

    c, J = sphere_centre_jacobian(robot, q, T_S_B, points)
    np.testing.assert_allclose(c, centres(cell), atol=1e-9)
    names = cell.parameter_names()
    assert J.shape == (7, 3, len(names)) and "beta2" in names
    h = 1e-6
    for k, name in enumerate(names[:-3]):  # c_E's columns: the flange axes, below
        step = np.zeros(len(names))
        step[k] = h
        fd = (centres(cell.updated(step)) - centres(cell.updated(-step))) / (2 * h)
        np.testing.assert_allclose(J[:, :, k], fd, atol=1e-5, rtol=1e-6, err_msg=name)
    R_S_E = (T_S_B @ forward_kinematics(robot, q))[:, :3, :3]
    np.testing.assert_allclose(J[:, :, -3:], R_S_E, atol=1e-12)


def test_an_updated_model_is_checked_at_the_door_and_stays_immutable(paper) -> None:
    """Updates skip re-validating what they keep (issue 16): a bad step is still refused, by name,
    and the new model's arrays are read-only like a validated one's."""
    true, _ = paper
    with pytest.raises(ValueError, match="step: contains NaN"):
        true.updated(np.full(len(true.parameter_names()), np.nan))
    with pytest.raises(ValueError, match=r"step: expected shape \(34\), got \(33,\)"):
        true.updated(np.zeros(33))
    moved = true.updated(np.full(len(true.parameter_names()), 1e-4))
    robot = moved.robot
    for arr in (moved.T_S_B, moved.c_E, robot.a, robot.alpha, robot.d, robot.theta_offset, robot.beta):
        assert not arr.flags.writeable
    assert robot.tilt_rows == true.robot.tilt_rows and moved.parameters is true.parameters
    assert RobotModel.from_dict(robot.to_dict()).to_dict() == robot.to_dict()
