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
from libcal.frames import rot_z
from libcal.kinematics import RobotModel, abb_confdata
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
    # 24 modified-DH entries and the Hayati tilt β2 of the row joining the parallel axes 2 and 3.
    assert len(rows) == 25 and rows[0].keys() == {"joint", "quantity", "nominal", "calibrated", "delta"}
    assert [r["joint"] for r in rows if r["quantity"] == "beta_rad"] == ["3"]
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
    assert "reachable    6 of 6 targets" in stdout  # the summary a person reads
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
    code, stdout, stderr = run_cli("correct", run_files.verified, targets, "-o", out, "--json")
    summary = json.loads(stdout)
    assert code == 1 and (summary["targets"], summary["reachable"]) == (2, 1)
    assert [(r["id"], r["line"], r["reachable"]) for r in summary["rows"]] == [
        ("w0", 2, True),
        ("far", 4, False),
    ]
    assert summary["configuration"]["unreachable"] == 1 and summary["max_position_error_mm"] < 1e-6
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


def _write_taught(path: Path, T: np.ndarray, columns: dict[str, np.ndarray]) -> None:
    """A target file of poses plus the given extra columns (one value per row)."""
    xyz, quat = poses_to_xyz_quat(T)
    lines = [",".join(["id", "x", "y", "z", "qx", "qy", "qz", "qw", *columns])]
    for i in range(len(T)):
        extra = [repr(float(v[i])) if v.dtype.kind == "f" else str(int(v[i])) for v in columns.values()]
        lines.append(",".join([f"w{i}", *_cells(xyz[i]), *_cells(quat[i]), *extra]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _taught_joints(robot: RobotModel) -> np.ndarray:
    """Readings in four branches of the IRB (both wrists, elbow in front and behind), away from
    singularities and limits."""
    return np.array(
        [
            [0.3, 0.4, -0.3, 0.5, 0.8, 0.2],
            [0.3, 0.4, -0.3, 0.5 - np.pi, -0.8, 0.2 + np.pi],
            [-0.5, 0.9, -2.2, 1.0, 0.6, -4.0],
            [-0.5, 0.9, -2.2, 1.0 + np.pi, -0.6, -4.0 + np.pi],
        ]
    )


def test_correct_keeps_the_taught_configuration(run_files: RunFiles, tmp_path: Path) -> None:
    result, _ = load_result(run_files.verified)
    nominal = result.prior.robot
    taught = _taught_joints(nominal)
    conf = abb_confdata(nominal, taught)
    assert conf[:, 3].tolist() == [0, 1, 2, 3]
    desired = forward_kinematics(nominal, taught)
    by_joints, by_conf = tmp_path / "j.csv", tmp_path / "c.csv"
    _write_taught(by_joints, desired, {f"q{j + 1}": taught[:, j] for j in range(6)})
    _write_taught(by_conf, desired, {c: conf[:, k] for k, c in enumerate(("cf1", "cf4", "cf6", "cfx"))})
    outs = []
    for src in (by_joints, by_conf):
        out = tmp_path / f"out-{src.name}"
        code, stdout, stderr = run_cli("correct", run_files.verified, src, "-o", out, "--json")
        assert code == 0, stderr
        counted = json.loads(stdout)["configuration"]
        assert counted == {"kept": 4, "free": 0, "changed": 0, "refused": 0, "unreachable": 0}
        rows = list(csv.DictReader(out.open(encoding="utf-8")))
        assert [r["configuration"] for r in rows] == ["kept"] * 4
        assert [int(r["branch"]) for r in rows] == [0, 1, 2, 3]
        assert [[int(r[c]) for c in ("cf1", "cf4", "cf6", "cfx")] for r in rows] == conf.tolist()
        outs.append(np.array([[float(r[f"q{j}"]) for j in range(1, 7)] for r in rows]))
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-6)
    assert np.abs(outs[0] - taught).max() < 0.05


def test_correct_refuses_a_configuration_change_by_name(run_files: RunFiles, tmp_path: Path) -> None:
    result, _ = load_result(run_files.verified)
    calibrated = result.model.robot
    taught = np.array([[0.3, 0.5, -0.2, 0.4, 0.8, 2 * np.pi - 1e-4]])  # axis 6 at its +360° limit
    desired = forward_kinematics(calibrated, taught)
    desired[0, :3, :3] = desired[0, :3, :3] @ rot_z(np.array(0.01))  # axis 6 would pass +360°
    src, out = tmp_path / "t.csv", tmp_path / "o.csv"
    _write_taught(src, desired, {f"q{j + 1}": taught[:, j] for j in range(6)})
    code, stdout, stderr = run_cli("correct", run_files.verified, src, "-o", out, "--json")
    (row,) = json.loads(stdout)["rows"]
    assert code == 1 and (row["configuration"], row["change"]) == ("refused", "axis 6 turns -360 deg")
    assert "refused, another configuration needed: w0 (line 2): axis 6 turns -360 deg" in stderr
    row = next(csv.DictReader(out.open(encoding="utf-8")))
    assert row["configuration"] == "refused" and row["q1"] == "" and row["change"] == "axis 6 turns -360 deg"
    code, stdout, stderr = run_cli(
        "correct", run_files.verified, src, "-o", out, "--allow-configuration-change"
    )
    assert code == 0 and "configuration changed (allowed): w0 (line 2): axis 6 turns -360 deg" in stderr
    row = next(csv.DictReader(out.open(encoding="utf-8")))
    assert row["configuration"] == "changed" and float(row["q6"]) == pytest.approx(0.01 - 1e-4, abs=1e-3)


@pytest.mark.parametrize(
    ("columns", "problem"),
    [
        (",cfx\n", "line 1: confdata columns must be all of cf1, cf4, cf6, cfx or none"),
        (",cf1,cf4,cf6,cfx\n", "line 2, column cfx: 9 is outside 0..7"),
        (",branch\n", "line 2, column branch: not an integer ('1.5')"),
        (",branch,cf1,cf4,cf6,cfx\n", "line 2, column branch: 2 disagrees with cfx 0"),
    ],
)
def test_bad_configuration_columns_name_line_and_column(tmp_path: Path, columns: str, problem: str) -> None:
    cells = {
        ",cfx\n": ",0",
        ",cf1,cf4,cf6,cfx\n": ",0,0,0,9",
        ",branch\n": ",1.5",
        ",branch,cf1,cf4,cf6,cfx\n": ",2,0,0,0,0",
    }[columns]
    path = tmp_path / "t.csv"
    path.write_text(f"x,y,z,qx,qy,qz,qw{columns}1,2,3,0,0,0,1{cells}\n", encoding="utf-8")
    with pytest.raises(DocumentError) as info:
        read_targets(path, 6)
    assert str(info.value).startswith(f"{path}: {problem}")


def test_a_branch_disagreeing_with_the_taught_joints_exits_2(run_files: RunFiles, tmp_path: Path) -> None:
    result, _ = load_result(run_files.verified)
    taught = _taught_joints(result.prior.robot)[:1]
    src, out = tmp_path / "t.csv", tmp_path / "o.csv"
    columns = {f"q{j + 1}": taught[:, j] for j in range(6)} | {"branch": np.array([3])}
    _write_taught(src, forward_kinematics(result.prior.robot, taught), columns)
    code, _, stderr = run_cli("correct", run_files.verified, src, "-o", out)
    assert code == 2 and not out.exists()
    assert f"{src}: line 2, column branch/cfx: 3 disagrees with the branch 0 of the taught joints" in stderr


#: The IRB 6650S as a ROS-Industrial support package writes it (link frames parallel to
#: base_link at zero), from the seed's Table I dimensions: (name, parent, child, xyz m, axis).
IRB_PACKAGE = (
    ("joint_1", "base_link", "link_1", "0 0 0.630", "0 0 1"),
    ("joint_2", "link_1", "link_2", "0.600 0 0", "0 1 0"),
    ("joint_3", "link_2", "link_3", "0 0 1.280", "0 1 0"),
    ("joint_4", "link_3", "link_4", "1.592 0 0.200", "1 0 0"),
    ("joint_5", "link_4", "link_5", "0 0 0", "0 1 0"),
    ("joint_6", "link_5", "link_6", "0.200 0 0", "1 0 0"),
)


def _irb_package(flip: str = "", fixed_after: str = "") -> str:
    links = ["base_link", *(f"link_{i}" for i in range(1, 7)), "tool0", *(["mid"] if fixed_after else [])]
    parts = ['<robot name="abb_irb6650s">', *(f'<link name="{n}"/>' for n in links)]
    for name, parent, child, xyz, axis in IRB_PACKAGE:
        if name == fixed_after:  # a fixed joint inserted before this one
            parts.append(
                f'<joint name="{name}-mid" type="fixed"><parent link="{parent}"/><child link="mid"/></joint>'
            )
            parent = "mid"
        ax = " ".join(str(-float(v)) for v in axis.split()) if name == flip else axis
        parts.append(
            f'<joint name="{name}" type="revolute"><origin xyz="{xyz}" rpy="0 0 0"/><parent link="{parent}"/>'
            f'<child link="{child}"/><axis xyz="{ax}"/>'
            '<limit lower="-3" upper="3" effort="0" velocity="2"/></joint>'
        )
    parts.append(
        '<joint name="joint_6-tool0" type="fixed"><parent link="link_6"/><child link="tool0"/>'
        f'<origin xyz="0 0 0" rpy="0 {np.pi / 2!r} 0"/></joint></robot>'
    )
    return "\n".join(parts)


def test_ros_overlay_makes_the_package_urdf_the_calibrated_robot(run_files: RunFiles, tmp_path: Path) -> None:
    import xml.etree.ElementTree as ET

    import yaml

    package = tmp_path / "irb6650s.urdf"
    package.write_text(_irb_package(), encoding="utf-8")
    out = tmp_path / "overlay.yaml"
    code, stdout, stderr = run_cli("ros-overlay", run_files.verified, "--urdf", package, "-o", out)
    assert code == 0, stderr
    assert stdout.strip() == f"wrote {out}, {out.with_suffix('.xacro')}"
    text = out.read_text(encoding="utf-8")
    assert (
        "# calibration sha256: " in text
        and "grindcell_calibrated_joints" in out.with_suffix(".xacro").read_text()
    )
    joints = yaml.safe_load(text)["joints"]
    root = ET.fromstring(package.read_text(encoding="utf-8"))
    for el in root.findall("joint"):
        if el.get("name") in joints:
            origin = el.find("origin")
            assert origin is not None
            origin.set("xyz", joints[el.get("name")]["urdf"]["xyz"])
            origin.set("rpy", joints[el.get("name")]["urdf"]["rpy"])
    applied = tmp_path / "calibrated.urdf"
    applied.write_text(ET.tostring(root, encoding="unicode"), encoding="utf-8")
    urdf = yourdfpy.URDF.load(str(applied), load_meshes=False)
    result, _ = load_result(run_files.verified)
    for q in result.model.robot.joint_limits.mean(axis=1)[None] + np.linspace(-0.5, 0.5, 4)[:, None]:
        urdf.update_cfg(q)
        T = urdf.get_transform("tool0", "base_link").copy()
        T[:3, 3] *= 1000.0
        np.testing.assert_allclose(T, forward_kinematics(result.model.robot, q)[0], atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"flip": "joint_2"}, "joint 'joint_2' is not axis 2 of robot 'abb-irb6650s'"),
        ({"fixed_after": "joint_3"}, "joint 'joint_3-mid': a fixed joint before the last revolute one"),
    ],
)
def test_ros_overlay_refuses_a_package_of_another_robot(
    run_files: RunFiles, tmp_path: Path, kwargs: dict[str, str], message: str
) -> None:
    package = tmp_path / "other.urdf"
    package.write_text(_irb_package(**kwargs), encoding="utf-8")
    out = tmp_path / "overlay.yaml"
    code, _, stderr = run_cli("ros-overlay", run_files.verified, "--urdf", package, "-o", out)
    assert code == 2 and str(package) in stderr and message in stderr
    assert not out.exists() and not out.with_suffix(".xacro").exists()
