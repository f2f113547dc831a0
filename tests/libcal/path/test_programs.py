"""Robot programs: each format written and read back by its own reader (tests/program_readers.py).

Targets re-read equal to the written ones to 1e-6 mm / 1e-6°; the configuration bits of all eight
arm branches on an ABB IRB 6650S and a KUKA KR 210 (axes 1, 4, 6 counted the other way) select, in
the controller's own closed form, exactly the joints written; the path's first and last moves are
off the belt; bad input is refused by name.
"""

from __future__ import annotations

import numpy as np
import pytest
from program_readers import read_krl, read_program_csv, read_rapid

from libcal import CellModel
from libcal.blade import NUCLEAR_SPEC, GrindingPath, raster_path
from libcal.kinematics import RobotModel, analytic_ik, branch_ids, forward_kinematics
from libcal.path import (
    MOVE_KINDS,
    JointPath,
    RobotProgram,
    default_belt_frame,
    grinding_program,
    krl_program,
    kuka_abc_to_matrix,
    matrix_to_kuka_abc,
    nominal_blade_clamping,
    plan_joint_path,
    program_csv,
    rapid_program,
    tool_in_base,
)
from libcal.robots import load_robot

CLEARANCE = 30.0


@pytest.fixture(scope="module")
def path() -> GrindingPath:
    return raster_path(NUCLEAR_SPEC, strips_per_side=2, spacing=40.0)


@pytest.fixture(scope="module")
def planned(paper: tuple[CellModel, CellModel], path: GrindingPath) -> tuple[JointPath, RobotProgram]:
    true, nominal = paper
    T_T_B = tool_in_base(default_belt_frame(), true)
    plan = plan_joint_path(true.robot, path, nominal_blade_clamping(), T_T_B, nominal=nominal.robot)
    assert plan.feasible
    program = grinding_program(
        true.robot, nominal.robot, path, plan, nominal_blade_clamping(), T_T_B,
        clearance=CLEARANCE, header=[("calibration", "cell-a/v3"), ("calibration sha256", "ab" * 32)],
    )  # fmt: skip
    return plan, program


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Rotation angle between (N, 3, 3) rotations, deg: ‖Ra − Rb‖_F = 2√2 sin(θ/2), exact near 0."""
    frob = np.linalg.norm(Ra - Rb, axis=(1, 2))
    return np.rad2deg(2 * np.arcsin(np.clip(frob / (2 * np.sqrt(2)), 0.0, 1.0)))


def _assert_same_poses(got: np.ndarray, want: np.ndarray) -> None:
    assert np.abs(got[:, :3, 3] - want[:, :3, 3]).max() < 1e-6  # mm
    assert _angle_deg(got[:, :3, :3], want[:, :3, :3]).max() < 1e-6  # deg


def _assert_same_moves(read, program: RobotProgram) -> None:  # type: ignore[no-untyped-def]
    assert read.kind == list(program.kind)
    np.testing.assert_allclose(read.speed, program.speeds[program.speed_index], rtol=1e-9)
    np.testing.assert_allclose(read.zone, program.zones[program.zone_index], atol=1e-9)


def test_cartesian_targets_are_the_controllers_pose_of_the_calibrated_joints(
    paper: tuple[CellModel, CellModel], planned: tuple[JointPath, RobotProgram]
) -> None:
    """Target filtering: the controller's nominal model, sent these poses, solves the calibrated joints."""
    _, nominal = paper
    plan, program = planned
    contact = np.flatnonzero(np.array(program.kind) == "contact")
    np.testing.assert_allclose(program.q[contact], plan.q, atol=0)
    np.testing.assert_allclose(program.T_B_E, forward_kinematics(nominal.robot, program.q), atol=1e-9)
    moved = np.linalg.norm(program.T_B_E[contact, :3, 3] - plan.T_B_E[:, :3, 3], axis=1)
    assert moved.min() > 0.1  # the correction is real: nominal and calibrated flange poses differ


def test_rapid_round_trip(planned: tuple[JointPath, RobotProgram]) -> None:
    _, program = planned
    read = read_rapid(rapid_program(program))
    _assert_same_poses(read.T_B_E, program.T_B_E)
    _assert_same_moves(read, program)
    # the belt as a fixed tool at the calibrated belt frame, the blade as the work object
    np.testing.assert_allclose(read.frames["tool"], program.T_B_T, atol=1e-8)
    np.testing.assert_allclose(read.frames["wobj"], program.T_E_W, atol=1e-8)
    assert read.header["calibration"] == "cell-a/v3" and read.header["calibration sha256"] == "ab" * 32
    cf = read.conf
    assert cf is not None and (cf[:, 3] == branch_ids(program.controller, program.q)).all()
    quadrants = np.floor(np.rad2deg(program.q[:, [0, 3, 5]]) / 90.0).astype(int)
    np.testing.assert_array_equal(cf[:, :3], quadrants)
    joints = read_rapid(rapid_program(program, mode="joints"))
    assert joints.q is not None and np.rad2deg(np.abs(joints.q - program.q)).max() < 1e-6


def test_krl_round_trip(planned: tuple[JointPath, RobotProgram]) -> None:
    _, program = planned
    src, dat = krl_program(program)
    read = read_krl(src, dat)
    _assert_same_poses(read.T_B_E, program.T_B_E)
    _assert_same_moves(read, program)
    assert read.q is not None and np.rad2deg(np.abs(read.q - program.q)).max() < 1e-6
    np.testing.assert_allclose(read.frames["base"], program.T_B_T, atol=1e-8)
    assert read.header["calibration"] == "cell-a/v3"
    # Turn: bit i set where axis i+1 is negative; Status bit 2: A5 negative
    turn = ((program.q < 0) * (1 << np.arange(6))).sum(axis=1)
    assert read.conf is not None
    np.testing.assert_array_equal(read.conf[:, 1], turn)
    np.testing.assert_array_equal(read.conf[:, 0] >> 2 & 1, program.q[:, 4] < 0)


def test_csv_round_trip(planned: tuple[JointPath, RobotProgram]) -> None:
    _, program = planned
    read = read_program_csv(program_csv(program))
    _assert_same_poses(read.T_B_E, program.T_B_E)
    _assert_same_moves(read, program)
    assert read.q is not None and np.abs(read.q - program.q).max() < 1e-9
    np.testing.assert_allclose(read.frames["T_B_T"], program.T_B_T, atol=1e-8)
    assert read.header["calibration"] == "cell-a/v3"


def test_first_and_last_moves_are_off_the_belt_and_strips_join_above_it(
    paper: tuple[CellModel, CellModel], path: GrindingPath, planned: tuple[JointPath, RobotProgram]
) -> None:
    """Run the re-read joints on the calibrated robot: where is each waypoint's contact frame in {T}?"""
    true, _ = paper
    _, program = planned
    read = read_rapid(rapid_program(program, mode="joints"))
    assert read.q is not None
    wp = [int(w) for w in program.waypoint]
    T_T_P = (
        tool_in_base(default_belt_frame(), true)
        @ forward_kinematics(true.robot, read.q)
        @ nominal_blade_clamping()
        @ path.T_W_P[wp]
    )
    height = T_T_P[:, 2, 3]  # along the belt's outward normal
    off = np.array([k != "contact" for k in read.kind])
    assert read.kind[0] == "approach" and read.kind[-1] == "retract"
    assert np.abs(height[off] - CLEARANCE).max() < 1e-6
    assert np.abs(T_T_P[~off, :3, 3]).max() < 1e-4  # contact targets on the belt's contact point
    # between two contact moves of different strips there is a retract and a link, both above the belt
    kinds = "".join(k[0] for k in read.kind)
    assert kinds.count("l") == len(np.unique(path.strip)) - 1
    assert "cl" not in kinds and "rc" not in kinds and "cr" in kinds and "lc" in kinds
    assert read.zone[-1] == 0.0 and (read.speed[off] == 200.0).all()


def _eight_branches(robot: RobotModel) -> np.ndarray:
    """Readings (8, 6) of one flange pose in each of the eight branches, inside the limits: the
    first of random readings whose pose the closed form reaches in all eight."""
    rng = np.random.default_rng(0)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    q = rng.uniform(lo, hi, size=(500, 6))
    sols, valid = analytic_ik(robot, forward_kinematics(robot, q))
    ok = valid & robot.within_limits(sols.reshape(-1, 6)).reshape(valid.shape)
    ids = branch_ids(robot, sols.reshape(-1, 6)).reshape(valid.shape)
    for s, good, b in zip(sols, ok, ids, strict=True):
        if len(set(b[good].tolist())) == 8:
            return np.array([s[np.flatnonzero(good & (b == k))[0]] for k in range(8)])
    raise AssertionError(f"{robot.name}: no pose reachable in all eight branches")


def _program_of(robot: RobotModel, q: np.ndarray) -> RobotProgram:
    M = len(q)
    return RobotProgram(
        q=q, T_B_E=forward_kinematics(robot, q), kind=("link",) * M, waypoint=np.arange(M),
        speed_index=np.zeros(M, int), zone_index=np.zeros(M, int), speeds=np.array([100.0]),
        speed_names=("vAir",), zones=np.array([0.0]), zone_names=("zStop",), T_B_T=np.eye(4),
        T_E_W=np.eye(4), controller=robot,
    )  # fmt: skip


def _controller_solution(robot: RobotModel, T: np.ndarray, matches) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The one reading the controller can take for pose ``T`` with the written configuration:
    every closed-form solution, every whole turn of axes 1, 4, 6 inside the limits, filtered."""
    sols, valid = analytic_ik(robot, T[None])
    found = []
    for s in sols[0][valid[0]]:
        for k1 in (-1, 0, 1):
            for k4 in (-1, 0, 1):
                for k6 in (-1, 0, 1):
                    c = s + 2 * np.pi * np.array([k1, 0, 0, k4, 0, k6])
                    if robot.within_limits(c[None])[0] and matches(c):
                        found.append(c)
    assert len(found) == 1, found
    return found[0]


@pytest.mark.parametrize("name", ["abb-irb6650s", "kuka-kr210-r2700"])
def test_configuration_of_all_eight_branches_selects_the_written_joints(name: str) -> None:
    robot = load_robot(name)
    q = _eight_branches(robot)
    assert len(q) == 8
    program = _program_of(robot, q)
    rapid = read_rapid(rapid_program(program))
    krl = read_krl(*krl_program(program))
    assert rapid.conf is not None and krl.conf is not None
    assert sorted(rapid.conf[:, 3].tolist()) == list(range(8))  # cfx 0-7, one per branch
    assert len(set(krl.conf[:, 0].tolist())) == 8  # Status differs in all eight
    # the two vendors' encodings of the same geometry: shoulder, elbow (inverted by KUKA), wrist
    cfx, status = rapid.conf[:, 3], krl.conf[:, 0]
    np.testing.assert_array_equal(status & 1, cfx >> 2 & 1)
    np.testing.assert_array_equal(status >> 1 & 1, 1 - (cfx >> 1 & 1))
    np.testing.assert_array_equal(status >> 2 & 1, cfx & 1)
    for i in range(8):
        abb = rapid.conf[i]

        def abb_ok(c: np.ndarray, abb: np.ndarray = abb) -> bool:
            quad = np.floor(np.rad2deg(c[[0, 3, 5]]) / 90.0 + 1e-9).astype(int)
            return bool((quad == abb[:3]).all() and branch_ids(robot, c)[0] == abb[3])

        def kuka_ok(c: np.ndarray, st: np.ndarray = krl.conf[i]) -> bool:
            turn = int(((c < 0) * (1 << np.arange(6))).sum())
            b = int(branch_ids(robot, c)[0])
            status = (b >> 2 & 1) | (1 - (b >> 1 & 1)) << 1 | (b & 1) << 2
            return turn == st[1] and status == st[0]

        assert rapid.T_B_E is not None and krl.T_B_E is not None
        np.testing.assert_allclose(_controller_solution(robot, rapid.T_B_E[i], abb_ok), q[i], atol=1e-6)
        np.testing.assert_allclose(_controller_solution(robot, krl.T_B_E[i], kuka_ok), q[i], atol=1e-6)


def test_kuka_abc_is_z_y_x_in_degrees() -> None:
    R = kuka_abc_to_matrix(np.array([30.0, -20.0, 10.0]))[0]
    a, b, c = np.deg2rad([30.0, -20.0, 10.0])
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-15)
    np.testing.assert_allclose(matrix_to_kuka_abc(R), [[30.0, -20.0, 10.0]], atol=1e-12)


def test_bad_programs_are_refused_by_name(
    paper: tuple[CellModel, CellModel], path: GrindingPath, planned: tuple[JointPath, RobotProgram]
) -> None:
    true, nominal = paper
    plan, program = planned
    T_T_B = tool_in_base(default_belt_frame(), true)
    args = (true.robot, nominal.robot, path, plan, nominal_blade_clamping(), T_T_B)
    with pytest.raises(ValueError, match="clearance: the approach of strip 0 is out of reach 3000 mm"):
        grinding_program(*args, clearance=3000.0)
    with pytest.raises(ValueError, match="air_speed: must be positive"):
        grinding_program(*args, air_speed=0.0)
    far = T_T_B @ np.array([[1, 0, 0, -3000.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    bad = plan_joint_path(true.robot, path, nominal_blade_clamping(), far, nominal=nominal.robot)
    with pytest.raises(ValueError, match=r"plan: not feasible \(\d+ problems\); no program is written"):
        grinding_program(true.robot, nominal.robot, path, bad, nominal_blade_clamping(), far)
    with pytest.raises(ValueError, match="module_name: must be a RAPID identifier, got '1x'"):
        rapid_program(program, module_name="1x")
    with pytest.raises(ValueError, match="mode: expected one of"):
        rapid_program(program, mode="tool0")
    with pytest.raises(ValueError, match="name: must be a KRL identifier of at most 24"):
        krl_program(program, name="a" * 25)
    with pytest.raises(ValueError, match="kind: expected 8 words of"):
        RobotProgram(
            **{**_fields(_program_of(nominal.robot, _eight_branches(nominal.robot))), "kind": ("x",) * 8}
        )
    assert set(program.kind) == set(MOVE_KINDS)


def _fields(p: RobotProgram) -> dict[str, object]:
    return {f: getattr(p, f) for f in RobotProgram.__dataclass_fields__}
