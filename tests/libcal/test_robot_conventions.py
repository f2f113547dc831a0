"""Joint directions, standard DH → modified DH, axis lines → modified DH, and the shipped robots
against their vendors' own conventions — every reference FK here is written from the source
convention, not from libcal."""

from __future__ import annotations

import numpy as np
import pytest

from libcal import available_robots, forward_kinematics, load_robot
from libcal.kinematics import (
    RobotModel,
    analytic_ik,
    flange_geometric_jacobian,
    has_spherical_wrist_layout,
    link_frames,
    modified_dh_from_axes,
    solve_ik,
    standard_to_modified_dh,
)
from libcal.planning import uniform_joint_poses

DEG = np.pi / 180.0


def rot(axis: tuple[float, float, float] | np.ndarray, angle: float) -> np.ndarray:
    """4×4 rotation about a unit axis through the origin (Rodrigues), by hand."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    T = np.eye(4)
    T[:3, :3] = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    return T


def trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)


def mdh_fk(rows: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Modified DH (Craig): Tx(a_{i-1}) Rx(α_{i-1}) Tz(d_i) Rz(θ_i); rows (a, α, d)."""
    T = np.eye(4)
    for (a, alpha, d), th in zip(rows, theta, strict=True):
        T = T @ trans(a, 0, 0) @ rot(X, alpha) @ trans(0, 0, d) @ rot(Z, th)
    return T


def sdh_fk(a: np.ndarray, alpha: np.ndarray, d: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Standard DH: Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)."""
    T = np.eye(4)
    for ai, al, di, th in zip(a, alpha, d, theta, strict=True):
        T = T @ rot(Z, th) @ trans(0, 0, di) @ trans(ai, 0, 0) @ rot(X, al)
    return T


def chain_fk(
    origins: list[np.ndarray], axes: list[tuple[float, float, float]], tool: np.ndarray, q
) -> np.ndarray:
    """A URDF-like chain: origin_i, then a turn by q_i about axis_i; then the fixed flange."""
    T = np.eye(4)
    for o, ax, qi in zip(origins, axes, q, strict=True):
        T = T @ o @ rot(ax, qi)
    return T @ tool


def chain_axes(origins, axes, tool):
    """Axis points and directions in the base, and the flange, at the zero reading."""
    T = np.eye(4)
    pts, dirs = [], []
    for o, ax in zip(origins, axes, strict=True):
        T = T @ o
        pts.append(T[:3, 3].copy())
        dirs.append(T[:3, :3] @ np.asarray(ax, dtype=float))
    return np.array(pts), np.array(dirs), T @ tool


# ---- joint direction -------------------------------------------------------------------------

MIXED = np.array([1.0, -1.0, 1.0, -1.0, -1.0, 1.0])


def with_direction(robot: RobotModel, direction: np.ndarray) -> RobotModel:
    data = robot.to_dict()
    for row, s in zip(data["rows"], direction, strict=True):
        row["direction"] = int(s)
    return RobotModel.from_dict(data)


@pytest.mark.parametrize("name", ["abb-irb6650s", "ur10"])
def test_direction_enters_fk_as_theta_equals_direction_q_plus_offset(name: str) -> None:
    robot = with_direction(load_robot(name), MIXED)
    q = uniform_joint_poses(robot, 20, np.random.default_rng(11))
    rows = np.stack([robot.a, robot.alpha, robot.d], axis=1)
    T = forward_kinematics(robot, q)
    for k in range(len(q)):
        np.testing.assert_allclose(T[k], mdh_fk(rows, MIXED * q[k] + robot.theta_offset), atol=1e-9)


def test_direction_jacobian_is_per_reading_by_finite_differences() -> None:
    robot = with_direction(load_robot("ur10"), MIXED)
    q = uniform_joint_poses(robot, 4, np.random.default_rng(12))
    J = flange_geometric_jacobian(link_frames(robot, q), robot.direction)
    h = 1e-6
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp, Tm = forward_kinematics(robot, q + dq), forward_kinematics(robot, q - dq)
        np.testing.assert_allclose((Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h), J[:, :3, i], atol=1e-5)
        dR = Tp[:, :3, :3] @ np.swapaxes(Tm[:, :3, :3], 1, 2)  # ≈ I + [ω]× · 2h
        omega = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], axis=1) / (2 * h)
        np.testing.assert_allclose(omega, J[:, 3:, i], atol=1e-6)


@pytest.mark.parametrize("name", ["abb-irb6650s", "ur10"])
def test_numerical_ik_with_mixed_directions(name: str) -> None:
    robot = with_direction(load_robot(name), MIXED)
    rng = np.random.default_rng(13)
    q = uniform_joint_poses(robot, 40, rng)
    seeds = np.clip(q + rng.normal(0, 0.05, q.shape), robot.joint_limits[:, 0], robot.joint_limits[:, 1])
    sol = solve_ik(robot, forward_kinematics(robot, q), seeds)
    assert sol.converged.mean() > 0.8
    np.testing.assert_allclose(
        forward_kinematics(robot, sol.q[sol.converged]),
        forward_kinematics(robot, q)[sol.converged],
        atol=1e-5,
    )


def test_analytic_ik_with_mixed_directions_finds_the_reading() -> None:
    robot = with_direction(load_robot("abb-irb6650s"), MIXED)
    q = uniform_joint_poses(robot, 200, np.random.default_rng(14))
    T = forward_kinematics(robot, q)
    Q, valid = analytic_ik(robot, T)
    for k in range(Q.shape[1]):
        np.testing.assert_allclose(forward_kinematics(robot, Q[:, k])[valid[:, k]], T[valid[:, k]], atol=1e-7)
    wrapped = np.angle(np.exp(1j * (Q - q[:, None, :])))
    assert (np.abs(wrapped).max(axis=2).min(axis=1) < 1e-7).all()


def test_bad_direction_is_refused_naming_row_and_joint() -> None:
    data = load_robot("ur10").to_dict()
    data["rows"][3]["direction"] = 0
    with pytest.raises(ValueError, match=r"rows\[3\]\.direction: must be 1 or -1, got 0"):
        RobotModel.from_dict(data)
    robot = load_robot("ur10")
    with pytest.raises(ValueError, match="direction: joint 2 has 2; each direction must be"):
        RobotModel(
            "x",
            robot.a,
            robot.alpha,
            robot.d,
            robot.theta_offset,
            robot.joint_limits,
            direction=[1, 2, 1, 1, 1, 1],
        )


def test_direction_survives_the_file_layout_and_dh_updates() -> None:
    robot = with_direction(load_robot("ur10"), MIXED)
    assert [r["direction"] for r in robot.to_dict()["rows"]] == [int(s) for s in MIXED]
    np.testing.assert_array_equal(robot.with_errors(np.full(24, 1e-3)).direction, MIXED)
    assert RobotModel.from_dict(load_robot("ur10").to_dict() | {}).direction.tolist() == [1.0] * 6


# ---- standard DH → modified DH ----------------------------------------------------------------


def test_standard_dh_converts_exactly_on_random_tables() -> None:
    rng = np.random.default_rng(21)
    for _ in range(20):
        n = int(rng.integers(2, 8))
        a = rng.uniform(-900, 900, n)
        alpha = rng.uniform(-np.pi, np.pi, n)
        d = rng.uniform(-900, 900, n)
        off = rng.uniform(-np.pi, np.pi, n)
        a[-1], alpha[-1] = 0.0, 0.0
        m = standard_to_modified_dh(a, alpha, d, off)
        robot = RobotModel("s", m.a, m.alpha, m.d, m.theta_offset, np.tile([-4.0, 4.0], (n, 1)))
        q = rng.uniform(-4, 4, (10, n))
        T = forward_kinematics(robot, q)
        for k in range(10):
            np.testing.assert_allclose(T[k], sdh_fk(a, alpha, d, q[k] + off), atol=1e-9)


def test_standard_dh_with_a_flange_offset_is_refused_naming_the_row() -> None:
    with pytest.raises(ValueError, match=r"row 6: standard DH a_6 = 80 mm"):
        standard_to_modified_dh(np.array([0, 1, 2, 3, 4, 80.0]), np.zeros(6), np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match=r"row 3: .*alpha_3 = 3.14"):
        standard_to_modified_dh(np.zeros(3), np.array([0, 0, 3.14]), np.zeros(3), np.zeros(3))


# ---- axis lines → modified DH -----------------------------------------------------------------


def random_chain(rng: np.random.Generator, n: int):
    """A random serial chain whose first axis meets the base x axis and whose flange is on the
    last axis (what modified DH can hold), with some parallel and intersecting axis pairs."""
    first = (
        trans(rng.uniform(-300, 300), 0, 0)
        @ rot(X, rng.choice([0, np.pi / 2, 0.3]))
        @ trans(0, 0, rng.uniform(0, 500))
    )
    origins, axes = [first @ rot(Z, rng.uniform(-np.pi, np.pi))], [Z]
    for _ in range(n - 1):
        shift = trans(*rng.uniform(-400, 400, 3)) if rng.random() < 0.7 else np.eye(4)
        origins.append(shift @ rot(rng.normal(size=3), rng.uniform(-np.pi, np.pi)))
        axes.append(tuple(rng.choice([X, Y, Z, tuple(rng.normal(size=3))])))
        if rng.random() < 0.3:
            origins[-1] = trans(rng.uniform(-400, 400), 0, 0)  # parallel or intersecting axes
            axes[-1] = axes[-2]
    ax = np.asarray(axes[-1], dtype=float) / np.linalg.norm(axes[-1])
    spin = rot(ax, rng.uniform(-np.pi, np.pi))
    along = trans(*(ax * rng.uniform(-200, 200)))
    # Flange: on the last axis, z along ±it, any x.
    z_to_axis = (
        rot(np.cross(Z, ax), np.arccos(np.clip(ax @ Z, -1, 1))) if abs(ax @ Z) < 1 - 1e-12 else np.eye(4)
    )
    flip = rot(X, np.pi) if rng.random() < 0.5 else np.eye(4)
    return origins, axes, along @ spin @ z_to_axis @ flip


def test_axis_lines_convert_exactly_on_random_chains() -> None:
    rng = np.random.default_rng(31)
    for _ in range(30):
        n = int(rng.integers(1, 8))
        origins, axes, tool = random_chain(rng, n)
        pts, dirs, T_E = chain_axes(origins, axes, tool)
        m = modified_dh_from_axes(pts, dirs, T_E)
        robot = RobotModel(
            "c", m.a, m.alpha, m.d, m.theta_offset, np.tile([-7.0, 7.0], (n, 1)), direction=m.direction
        )
        q = rng.uniform(-4, 4, (8, n))
        T = forward_kinematics(robot, q)
        for k in range(len(q)):
            np.testing.assert_allclose(T[k], chain_fk(origins, axes, tool, q[k]), atol=1e-9)


def test_axis_lines_refuse_a_flange_off_the_last_axis_naming_the_joint() -> None:
    origins, axes = [trans(0, 0, 400), trans(300, 0, 0)], [Z, Y]
    pts, dirs, _ = chain_axes(origins, axes, np.eye(4))
    on_axis = rot(X, -np.pi / 2)  # flange z along joint 2's y axis
    modified_dh_from_axes(pts, dirs, chain_fk(origins, axes, on_axis, [0, 0]), ["j1", "wrist_3"])
    with pytest.raises(ValueError, match=r"wrist_3: the flange origin is 50 mm off"):
        modified_dh_from_axes(
            pts, dirs, chain_fk(origins, axes, trans(50, 0, 0) @ on_axis, [0, 0]), ["j1", "wrist_3"]
        )
    with pytest.raises(ValueError, match=r"wrist_3: the flange z axis is 90° off"):
        modified_dh_from_axes(pts, dirs, chain_fk(origins, axes, np.eye(4), [0, 0]), ["j1", "wrist_3"])


def test_axis_lines_refuse_a_first_axis_off_the_base_x_axis() -> None:
    with pytest.raises(ValueError, match="j1: its axis does not cross the base x axis"):
        modified_dh_from_axes(np.array([[0.0, 100.0, 0.0]]), np.array([Z]), trans(0, 100, 0), ["j1"])
    with pytest.raises(ValueError, match="j1: its axis is not perpendicular"):
        modified_dh_from_axes(np.array([[0.0, 0.0, 0.0]]), np.array([X]), rot(Y, np.pi / 2), ["j1"])


# ---- the shipped robots against their vendors' conventions ------------------------------------


def kuka_kr210_r2700_fk(q_deg: np.ndarray) -> np.ndarray:
    """KUKA's principal dimensions of the KR 210 R2700 extra (mm), A1..A6 in degrees as KUKA counts
    them: A1 clockwise seen from above (about −z), A2/A3/A5 about +y (positive lowers the arm), A4
    and A6 about −x along the arm; $FLANGE z out of the flange."""
    origins = [
        trans(0, 0, 675),
        trans(350, 0, 0),
        trans(1150, 0, 0),
        trans(0, 0, -41),
        trans(1200, 0, 0),
        trans(215, 0, 0),
    ]
    axes = [(0, 0, -1), Y, Y, (-1, 0, 0), Y, (-1, 0, 0)]
    return chain_fk(origins, axes, rot(Y, np.pi / 2), q_deg * DEG)


def fanuc_m20ia_fk(q_deg: np.ndarray) -> np.ndarray:
    """FANUC's M-20iA dimensions (mm): J2 525 up / 150 out, J2–J3 790, J3–J4 250 up, J3–J5 835, J5
    to faceplate 100; J3 relative to the J2 arm (decoupled), angles in degrees."""
    origins = [
        trans(0, 0, 525),
        trans(150, 0, 0),
        trans(0, 0, 790),
        trans(0, 0, 250),
        trans(835, 0, 0),
        trans(100, 0, 0),
    ]
    axes = [Z, Y, (0, -1, 0), (-1, 0, 0), (0, -1, 0), (-1, 0, 0)]
    return chain_fk(origins, axes, rot(Y, -np.pi / 2) @ rot(X, np.pi), q_deg * DEG)


def ur_standard_fk(d_m, a_m, alpha):
    """Universal Robots' standard-DH table in metres, as UR publishes it; returns mm."""

    def fk(q_deg: np.ndarray) -> np.ndarray:
        T = sdh_fk(np.array(a_m) * 1000, np.array(alpha), np.array(d_m) * 1000, q_deg * DEG)
        return T

    return fk


def abb_table_i_fk(q_deg: np.ndarray) -> np.ndarray:
    """The seed paper's Table I (modified DH, mm, degrees), with its θ offsets."""
    rows = np.array(
        [
            [0, 0, 630],
            [600, -90 * DEG, 0],
            [1280, 0, 0],
            [200, -90 * DEG, 1592],
            [0, -90 * DEG, 0],
            [0, 90 * DEG, 200],
        ]
    )
    return mdh_fk(rows, (q_deg + np.array([0, -90, 0, 180, 0, 0])) * DEG)


HALF = np.pi / 2
SOURCES = {
    "abb-irb6650s": abb_table_i_fk,
    "kuka-kr210-r2700": kuka_kr210_r2700_fk,
    "fanuc-m20ia": fanuc_m20ia_fk,
    "ur10": ur_standard_fk(
        [0.1273, 0, 0, 0.163941, 0.1157, 0.0922], [0, -0.612, -0.5723, 0, 0, 0], [HALF, 0, 0, HALF, -HALF, 0]
    ),
    "ur10e": ur_standard_fk(
        [0.1807, 0, 0, 0.17415, 0.11985, 0.11655],
        [0, -0.6127, -0.57155, 0, 0, 0],
        [HALF, 0, 0, HALF, -HALF, 0],
    ),
}


def test_every_shipped_robot_has_a_source_test() -> None:
    assert sorted(SOURCES) == available_robots()
    for name in available_robots():
        meta = load_robot(name).metadata
        assert meta["source"] and meta["repeatability_mm"] > 0 and meta["reach_mm"] > 0


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_shipped_robot_fk_equals_its_source_convention(name: str) -> None:
    robot = load_robot(name)
    q = uniform_joint_poses(robot, 50, np.random.default_rng(41))
    T = forward_kinematics(robot, q)
    for k in range(len(q)):
        np.testing.assert_allclose(T[k], SOURCES[name](np.degrees(q[k])), atol=1e-9, rtol=0)


def test_kuka_limits_and_directions_are_kukas() -> None:
    robot = load_robot("kuka-kr210-r2700")
    assert robot.direction.tolist() == [-1, 1, 1, -1, 1, -1]
    np.testing.assert_allclose(
        np.degrees(robot.joint_limits),
        [[-185, 185], [-140, -5], [-120, 155], [-350, 350], [-125, 125], [-350, 350]],
    )
    assert has_spherical_wrist_layout(robot)
    # KUKA's home {A2 −90°, A3 +90°}: arm up, forearm forward; flange 350 + 1200 + 215 out.
    T = forward_kinematics(robot, np.array([0, -90, 90, 0, 0, 0]) * DEG)[0]
    np.testing.assert_allclose(T[:3, 3], [1765.0, 0.0, 675 + 1150 - 41], atol=1e-9)


def test_urdf_export_turns_reversed_joints_the_other_way(tmp_path) -> None:
    import yourdfpy

    from libcal import CellModel
    from libcal.export import cell_urdf

    robot = load_robot("kuka-kr210-r2700")
    cell = CellModel(robot, np.eye(4), np.array([10.0, -5.0, 150.0]))
    path = tmp_path / "kr210.urdf"
    path.write_text(cell_urdf(cell))
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False)
    for q in uniform_joint_poses(robot, 10, np.random.default_rng(51)):
        urdf.update_cfg(q)
        T = urdf.get_transform("link_6", "scanner").copy()
        T[:3, 3] *= 1000.0
        np.testing.assert_allclose(T, forward_kinematics(robot, q)[0], atol=1e-9)


def test_identification_recovers_dh_errors_of_a_robot_with_reversed_joints() -> None:
    """Simulate → perturb → recover on the KR210 (directions −1 on A1, A4, A6): the DH errors act
    on θ, so the direction must not change what is identified or how well."""
    from libcal import CellModel
    from libcal.identification import Observations, calibrate_identified
    from libcal.simulation import random_dh_errors

    rng = np.random.default_rng(61)
    robot = load_robot("kuka-kr210-r2700")
    T_S_B = np.linalg.inv(trans(1800.0, 0.0, 900.0) @ rot(Y, -np.pi / 2))
    c_E = np.array([15.0, -10.0, 180.0])
    true = CellModel(robot.with_errors(random_dh_errors(robot, rng)), T_S_B, c_E)
    q = uniform_joint_poses(robot, 80, rng)
    result = calibrate_identified(Observations(q, true.predict_centres(q)), CellModel(robot, T_S_B, c_E))
    assert result.converged
    q_test = uniform_joint_poses(robot, 50, rng)
    err = np.linalg.norm(result.model.predict_centres(q_test) - true.predict_centres(q_test), axis=1)
    assert err.max() < 1e-6
    assert len(result.identified) == 27 and "beta2" in result.identified  # 26 of MDH and the tilt of axes 2–3
