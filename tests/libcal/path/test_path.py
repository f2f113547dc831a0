"""Path transformation: eq. (1), one configuration, reported problems, outputs and ABB conventions."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from libcal import CellModel
from libcal.blade import NUCLEAR_SPEC, GrindingPath, raster_path
from libcal.frames import make_transform, rot_z, rotvec_to_matrix
from libcal.kinematics import RobotModel, branch_ids, forward_kinematics
from libcal.path import (
    T_T_P_CONTACT,
    JointPath,
    abb_quaternion_to_matrix,
    confdata,
    default_belt_frame,
    flange_targets,
    matrix_to_abb_quaternion,
    nominal_blade_clamping,
    path_to_csv,
    path_to_dict,
    plan_joint_path,
    tool_in_base,
)
from libcal.simulation import paper_cell


@pytest.fixture(scope="module")
def path() -> GrindingPath:
    return raster_path(NUCLEAR_SPEC, strips_per_side=3, spacing=25.0)


def test_flange_targets_satisfy_eq_1(path: GrindingPath) -> None:
    T_E_W = nominal_blade_clamping() @ make_transform(
        rotvec_to_matrix(np.array([0.01, -0.02, 0.03])), np.ones(3)
    )
    T_T_B = tool_in_base(default_belt_frame(), paper_cell()[0])
    T_B_E = flange_targets(path, T_E_W, T_T_B)
    T_T_P = T_T_B @ T_B_E @ T_E_W @ path.T_W_P
    assert np.allclose(T_T_P, T_T_P_CONTACT, atol=1e-9)


def test_joint_path_is_exact_on_the_calibrated_robot_in_one_configuration(
    paper: tuple[CellModel, CellModel], path: GrindingPath
) -> None:
    true, nominal = paper
    plan = plan_joint_path(
        true.robot,
        path,
        nominal_blade_clamping(),
        tool_in_base(default_belt_frame(), true),
        nominal=nominal.robot,
    )
    assert plan.feasible, plan.problems[:3]
    assert plan.ok.all()
    reached = forward_kinematics(true.robot, plan.q)
    assert np.abs(reached[:, :3, 3] - plan.T_B_E[:, :3, 3]).max() < 1e-4
    assert np.all(true.robot.within_limits(plan.q))
    same = path.strip[1:] == path.strip[:-1]
    assert np.abs(np.diff(plan.q, axis=0))[same].max() < 0.1  # no wrist flips inside a strip
    assert np.all(plan.joint_speed >= 0)


def test_unreachable_waypoints_are_reported_not_clipped(
    paper: tuple[CellModel, CellModel], path: GrindingPath
) -> None:
    true, nominal = paper
    far = tool_in_base(default_belt_frame(), true) @ make_transform(
        np.eye(3), np.array([-3000.0, 0.0, 0.0])
    )  # belt 3 m out
    plan = plan_joint_path(true.robot, path, nominal_blade_clamping(), far, nominal=nominal.robot)
    assert not plan.feasible
    kinds = {p.kind for p in plan.problems}
    assert "unreachable" in kinds
    unreachable = [p.index for p in plan.problems if p.kind == "unreachable"]
    assert not plan.ok[unreachable].any()
    assert np.all(plan.position_error[unreachable] > 1.0)


def test_joint_limits_and_speeds_are_reported(paper: tuple[CellModel, CellModel], path: GrindingPath) -> None:
    true, nominal = paper
    rows = true.robot.to_dict()
    rows["rows"][5]["q_min_rad"], rows["rows"][5]["q_max_rad"] = (
        -2.0,
        2.0,
    )  # joint 6 cannot turn the blade over
    tight = RobotModel.from_dict(rows)
    plan = plan_joint_path(
        tight, path, nominal_blade_clamping(), tool_in_base(default_belt_frame(), true), nominal=nominal.robot
    )
    assert {p.kind for p in plan.problems} & {"joint-limit", "configuration", "unreachable"}
    fast = GrindingPath(path.T_W_P, path.feed * 1e4, path.strip, path.side)
    plan = plan_joint_path(
        true.robot,
        fast,
        nominal_blade_clamping(),
        tool_in_base(default_belt_frame(), true),
        nominal=nominal.robot,
    )
    speed = [p for p in plan.problems if p.kind == "joint-speed"]
    assert speed and "rad/s" in speed[0].detail


def test_json_and_csv_outputs(paper: tuple[CellModel, CellModel], path: GrindingPath) -> None:
    true, nominal = paper
    plan = plan_joint_path(
        true.robot,
        path,
        nominal_blade_clamping(),
        tool_in_base(default_belt_frame(), true),
        nominal=nominal.robot,
    )
    doc = json.loads(json.dumps(path_to_dict(path, plan)))
    assert len(doc["waypoints"]) == len(path) and doc["feasible"] is True
    assert np.allclose(doc["waypoints"][3]["q_rad"], plan.q[3])
    rows = list(csv.DictReader(io.StringIO(path_to_csv(path, plan))))
    assert len(rows) == len(path)
    assert float(rows[2]["q6_rad"]) == pytest.approx(plan.q[2, 5], abs=1e-8)


def test_abb_quaternion_is_w_first() -> None:
    q = matrix_to_abb_quaternion(rot_z(np.array(np.pi / 2)))
    assert np.allclose(q, [[np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]])


@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3))
def test_abb_quaternion_round_trip(rv: list[float]) -> None:
    R = rotvec_to_matrix(np.array(rv))
    q = matrix_to_abb_quaternion(R)
    assert q[0, 0] >= 0 and np.linalg.norm(q) == pytest.approx(1.0)
    assert np.allclose(abb_quaternion_to_matrix(q)[0], R, atol=1e-12)


def test_confdata_quadrants(paper: tuple[CellModel, CellModel]) -> None:
    q = np.array([[0.1, 0, 0, -0.1, 0.5, 3.5], [-1.7, 0, 0, 1.6, -0.5, -0.1]])
    assert confdata(paper[1].robot, q).tolist() == [[0, -1, 2, 0], [-2, 1, -1, 1]]
    # cfx is ABB's 0-7, not axis 5's sign alone: the arm reaching back over itself (lower arm
    # tilted back, forearm folded up) is behind axis 1 and behind the lower arm.
    back = np.array(
        [
            [0.2, -0.6, -2.6, 0.3, 0.5, 0.1],
            [0.2, -0.6, -2.6, 0.3, -0.5, 0.1],
            [0.2, 0.3, -2.0, 0.3, -0.5, 0.1],
        ]
    )
    assert confdata(paper[1].robot, back)[:, 3].tolist() == [6, 7, 3]
    with pytest.raises(ValueError, match="q: quaternion of zero norm"):
        abb_quaternion_to_matrix(np.zeros(4))


def _plan(paper: tuple[CellModel, CellModel], path: GrindingPath, **kwargs: Any) -> JointPath:
    true, nominal = paper
    T_T_B = tool_in_base(default_belt_frame(), true)
    return plan_joint_path(true.robot, path, nominal_blade_clamping(), T_T_B, nominal=nominal.robot, **kwargs)


def test_path_keeps_one_branch_at_every_waypoint(
    paper: tuple[CellModel, CellModel], path: GrindingPath
) -> None:
    plan = _plan(paper, path)
    assert plan.feasible
    assert (branch_ids(paper[0].robot, plan.q) == plan.branch).all()


def test_requested_branch_is_kept_or_reported(paper: tuple[CellModel, CellModel], path: GrindingPath) -> None:
    default = _plan(paper, path)
    for wanted in range(8):
        plan = _plan(paper, path, branch=wanted)
        assert plan.branch == wanted
        got = branch_ids(paper[0].robot, plan.q)
        flagged = {
            p.index for p in plan.problems if p.kind in ("unreachable", "configuration", "joint-limit")
        }
        # Never another branch silently: a waypoint off the branch has a problem reported.
        assert set(np.flatnonzero(got != wanted).tolist()) <= flagged
        if wanted == default.branch:
            assert plan.feasible
    flipped = _plan(paper, path, branch=default.branch ^ 1)  # the wrist flipped
    assert (branch_ids(paper[0].robot, flipped.q)[flipped.ok] == default.branch ^ 1).all()
    assert flipped.ok.any()


def test_seed_reading_sets_branch_and_turns(paper: tuple[CellModel, CellModel], path: GrindingPath) -> None:
    default = _plan(paper, path)
    seed = default.q[0].copy()
    seed[5] += 2 * np.pi if seed[5] < 0 else -2 * np.pi  # the same pose one turn of axis 6 away
    plan = _plan(paper, path, q_seed=seed)
    assert plan.branch == default.branch
    assert abs(plan.q[0, 5] - seed[5]) < 0.1
    with pytest.raises(ValueError, match="branch: 3 disagrees with q_seed's branch"):
        _plan(paper, path, q_seed=np.zeros(6), branch=3)
    with pytest.raises(ValueError, match="branch: expected an id 0-7, got 8"):
        _plan(paper, path, branch=8)
    with pytest.raises(ValueError, match="q_seed: contains NaN"):
        _plan(paper, path, q_seed=np.full(6, np.nan))
