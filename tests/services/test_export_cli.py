"""``grindcell export`` and ``grindcell correct`` end to end, and the target CSV files."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from cli_helpers import RunFiles, run_cli
from scipy.spatial.transform import Rotation

from libcal import forward_kinematics
from libcal.robots import load_robot
from schemas import RobotSpec
from services.io import (
    DocumentError,
    load_result,
    poses_from_xyz_quat,
    poses_to_xyz_quat,
    read_targets,
    robot_from_spec,
)
from services.workflows import SimulatedRun


def test_export_urdf_loads_and_matches_the_calibrated_model(run_files: RunFiles, tmp_path: Path) -> None:
    out = tmp_path / "cell.urdf"
    code, stdout, stderr = run_cli("export", run_files.verified, "--format", "urdf", "-o", out)
    assert code == 0, stderr
    assert stdout.strip() == f"wrote {out}"
    result, _ = load_result(run_files.verified)
    urdf = yourdfpy.URDF.load(str(out), load_meshes=False)
    for q in result.model.robot.joint_limits.mean(axis=1)[None] + np.linspace(-0.5, 0.5, 4)[:, None]:
        urdf.update_cfg(q)
        T = urdf.get_transform("sphere_centre", "scanner")
        np.testing.assert_allclose(1000.0 * T[:3, 3], result.model.predict_centres(q)[0], atol=1e-9)


def test_export_dh_table_and_robot_json(run_files: RunFiles, tmp_path: Path) -> None:
    result, doc = load_result(run_files.verified)
    dh = tmp_path / "dh.csv"
    assert run_cli("export", run_files.verified, "--format", "dh", "-o", dh)[0] == 0
    rows = list(csv.DictReader(dh.open(encoding="utf-8")))
    assert len(rows) == 24 and rows[0].keys() == {"joint", "quantity", "nominal", "calibrated", "delta"}
    d2 = next(r for r in rows if (r["joint"], r["quantity"]) == ("2", "d_mm"))
    assert float(d2["calibrated"]) == pytest.approx(result.model.robot.d[1], abs=1e-9)

    js = tmp_path / "robot.json"
    assert run_cli("export", run_files.verified, "--format", "json", "-o", js)[0] == 0
    spec = RobotSpec.model_validate(json.loads(js.read_text(encoding="utf-8")))
    robot = robot_from_spec(spec)
    np.testing.assert_array_equal(robot.dh_params, result.model.robot.dh_params)
    assert spec.metadata["dataset_sha256"] == doc.dataset_sha256
    assert spec.metadata["calibration_method"] == "identified"


def test_export_refuses_an_unknown_format(run_files: RunFiles, tmp_path: Path) -> None:
    code, _, stderr = run_cli("export", run_files.result, "--format", "step", "-o", tmp_path / "x")
    assert code == 2 and "'step' is not one of" in stderr and not (tmp_path / "x").exists()


def _cells(values: np.ndarray) -> list[str]:
    return [repr(float(v)) for v in values]


def _write_targets(path: Path, T: np.ndarray, extra: list[str] | None = None) -> None:
    xyz, quat = poses_to_xyz_quat(T)
    lines = ["id,x,y,z,qx,qy,qz,qw"]
    lines += [",".join([f"w{i}", *_cells(xyz[i]), *_cells(quat[i])]) for i in range(len(T))]
    path.write_text("\n".join(lines + (extra or [])) + "\n", encoding="utf-8")


def test_correct_round_trip(small_run: SimulatedRun, run_files: RunFiles, tmp_path: Path) -> None:
    result, _ = load_result(run_files.verified)
    nominal = result.prior.robot
    q_ref = small_run.train.observations.q[:6]
    desired = forward_kinematics(nominal, q_ref)  # where the nominal model says the flange is
    targets, out = tmp_path / "targets.csv", tmp_path / "corrected.csv"
    _write_targets(targets, desired)
    code, stdout, stderr = run_cli("correct", run_files.verified, targets, "-o", out)
    assert code == 0, stderr
    assert "reachable    6 of 6 targets" in stdout
    rows = list(csv.DictReader(out.open(encoding="utf-8")))
    assert [r["id"] for r in rows] == [f"w{i}" for i in range(6)]
    assert all(r["reachable"] == "true" for r in rows)
    q = np.array([[float(r[f"q{j}"]) for j in range(1, 7)] for r in rows])
    reached = forward_kinematics(result.model.robot, q)  # the calibrated robot at the new joints
    np.testing.assert_allclose(reached[:, :3, 3], desired[:, :3, 3], atol=1e-6)
    np.testing.assert_allclose(reached[:, :3, :3], desired[:, :3, :3], atol=1e-9)
    # The Cartesian command is the nominal model's pose at those joints.
    cmd = poses_from_xyz_quat(
        np.array([[float(r[c]) for c in "xyz"] for r in rows]),
        np.array([[float(r[c]) for c in ("qx", "qy", "qz", "qw")] for r in rows]),
    )
    np.testing.assert_allclose(cmd, forward_kinematics(nominal, q), atol=1e-9)
    assert np.linalg.norm(cmd[:, :3, 3] - desired[:, :3, 3], axis=1).max() > 0.01  # it is a correction


def test_correct_reports_unreachable_rows_and_never_clips(run_files: RunFiles, tmp_path: Path) -> None:
    result, _ = load_result(run_files.verified)
    desired = forward_kinematics(result.prior.robot, result.prior.robot.joint_limits.mean(axis=1)[None])
    targets, out = tmp_path / "targets.csv", tmp_path / "corrected.csv"
    _write_targets(targets, desired, ["", "far,9000,0,0,0,0,0,1"])
    code, stdout, stderr = run_cli("correct", run_files.verified, targets, "-o", out)
    assert code == 1 and "reachable    1 of 2 targets" in stdout
    assert "unreachable: far (line 4)" in stderr
    far = list(csv.DictReader(out.open(encoding="utf-8")))[1]
    assert far["reachable"] == "false" and far["q1"] == "" and far["x"] == ""
    assert float(far["position_error_mm"]) > 1000


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("x,y,z,qx,qy,qz\n1,2,3,0,0,0\n", "line 1: missing column qw"),
        ("x,y,z,qx,qy,qz,qw\n1,2,3,0,0,0,1\n1,a,3,0,0,0,1\n", "line 3, column y: not a number ('a')"),
        ("x,y,z,qx,qy,qz,qw\n1,2,3,0,0,0,0.9\n", "line 2, columns qx..qw: quaternion norm 0.9 is not 1"),
        ("x,y,z,qx,qy,qz,qw,q1\n1,2,3,0,0,0,1,0\n", "line 1: seed joint columns must be all of q1"),
        ("x,y,z,qx,qy,qz,qw\n", "no target rows"),
    ],
)
def test_bad_target_files_name_line_and_column(tmp_path: Path, text: str, problem: str) -> None:
    path = tmp_path / "t.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DocumentError) as info:
        read_targets(path, 6)
    assert str(info.value).startswith(f"{path}: {problem}")


def test_bad_target_file_exits_2(run_files: RunFiles, tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    path.write_text("x,y\n", encoding="utf-8")
    code, _, stderr = run_cli("correct", run_files.result, path, "-o", tmp_path / "o.csv")
    assert code == 2 and f"{path}: line 1: missing columns z, qx, qy, qz, qw" in stderr
    assert not (tmp_path / "o.csv").exists()


def test_quaternions_are_x_y_z_w_and_round_trip() -> None:
    rng = np.random.default_rng(0)
    R = Rotation.random(20, random_state=1)
    T = poses_from_xyz_quat(rng.normal(size=(20, 3)) * 500, R.as_quat())
    xyz, quat = poses_to_xyz_quat(T)
    assert (quat[:, 3] >= 0).all()
    np.testing.assert_allclose(poses_from_xyz_quat(xyz, quat), T, atol=1e-12)
    # 90° about z: (x, y, z, w) = (0, 0, sin 45°, cos 45°).
    Tz = poses_from_xyz_quat(np.zeros((1, 3)), np.array([[0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]]))
    np.testing.assert_allclose(Tz[0, :3, 0], [0.0, 1.0, 0.0], atol=1e-12)


def test_seed_columns_are_read_as_joint_seeds(tmp_path: Path) -> None:
    robot = load_robot("ur10")
    q = robot.joint_limits.mean(axis=1) + 0.3
    xyz, quat = poses_to_xyz_quat(forward_kinematics(robot, q[None]))
    cells = [*_cells(xyz[0]), *_cells(quat[0]), *_cells(q)]
    path = tmp_path / "t.csv"
    header = "x,y,z,qx,qy,qz,qw," + ",".join(f"q{j}" for j in range(1, 7))
    path.write_text(f"{header}\n{','.join(cells)}\n", encoding="utf-8")
    targets = read_targets(path, 6)
    assert targets.ids == ("t000",) and targets.lines == (2,)
    assert targets.q_near is not None
    np.testing.assert_allclose(targets.q_near[0], q)
