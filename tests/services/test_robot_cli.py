"""``grindcell robot …``: vendor tables and URDFs to robot files, checked; validate, show, list.

Models made here are compared with the shipped robots, whose FK tests/libcal/test_robot_conventions.py
proves equal to the vendor's own convention, and URDF imports with yourdfpy's FK of the same file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from cli_helpers import run_cli

from libcal import available_robots, forward_kinematics, load_robot
from libcal.planning import uniform_joint_poses
from services.io import resolve_robot

# The KR 210 R2700 extra as a user types it from a standard-DH sheet: mm, degrees, KUKA's limits,
# A1/A4/A6 counting the other way.
KR210_STANDARD = """\
a,alpha,d,theta_offset,q_min,q_max,direction
350,-90,675,0,-185,185,-1
1150,0,0,0,-140,-5,1
41,90,0,90,-120,155,1
0,-90,1200,0,-350,350,-1
0,90,0,0,-125,125,1
0,0,215,0,-350,350,-1
"""

KR210_RADIANS = """\
a,alpha,d,theta_offset,q_min,q_max,direction
350,-1.5708,675,0,-3.2289,3.2289,-1
1150,0,0,0,-2.4435,-0.0873,1
41,1.5708,0,1.5708,-2.0944,2.7053,1
0,-1.5708,1200,0,-6.1087,6.1087,-1
0,1.5708,0,0,-2.1817,2.1817,1
0,0,215,0,-6.1087,6.1087,-1
"""


def metres(table: str) -> str:
    """The same table with the lengths (a, d) in metres."""
    lines = table.splitlines()
    out = [lines[0]]
    for line in lines[1:]:
        c = line.split(",")
        c[0], c[2] = f"{float(c[0]) / 1000:g}", f"{float(c[2]) / 1000:g}"
        out.append(",".join(c))
    return "\n".join(out) + "\n"


def assert_same_fk(a, b, n: int = 40) -> None:
    q = uniform_joint_poses(a, n, np.random.default_rng(7))
    np.testing.assert_allclose(forward_kinematics(a, q), forward_kinematics(b, q), atol=1e-9, rtol=0)


def new(tmp_path: Path, table: str, *flags: str) -> tuple[int, str, str, Path]:
    src, out = tmp_path / "table.csv", tmp_path / "robot.json"
    src.write_text(table)
    code, stdout, stderr = run_cli(
        "robot", "new", "--table", src, "-o", out, "--name", "my-kr210", "--source", "KUKA data sheet", *flags
    )
    return code, stdout, stderr, out


def test_new_from_a_standard_dh_table_in_degrees_is_the_shipped_kr210(tmp_path: Path) -> None:
    code, stdout, stderr, out = new(
        tmp_path, KR210_STANDARD, "--convention", "standard", "--length-unit", "mm", "--angle-unit", "deg",
        "--repeatability", "0.06",
    )  # fmt: skip
    assert code == 0, stderr
    assert "read 6 rows" in stderr and "standard DH, lengths in mm, angles in deg" in stderr
    assert "-140" in stderr and "(direction -1): 1, 4, 6" in stderr
    assert "wrote" in stdout
    robot = resolve_robot(str(out))
    assert robot.metadata["source"] == "KUKA data sheet" and robot.metadata["repeatability_mm"] == 0.06
    assert_same_fk(robot, load_robot("kuka-kr210-r2700"))


def test_the_same_table_in_metres_gives_the_same_robot(tmp_path: Path) -> None:
    code, _, stderr, out = new(
        tmp_path, metres(KR210_STANDARD), "--convention", "standard", "--length-unit", "m"
    )
    assert code == 0, stderr
    assert "lengths in m," in stderr and "1.15" in stderr  # echoed in the user's units
    assert_same_fk(resolve_robot(str(out)), load_robot("kuka-kr210-r2700"))


def test_template_is_a_table_that_makes_the_ur10e(tmp_path: Path) -> None:
    template = tmp_path / "template.csv"
    code, _, stderr = run_cli("robot", "new", "--template", template)
    assert code == 0, stderr
    assert "direction" in template.read_text() and template.read_text().startswith("#")
    out = tmp_path / "ur10e.json"
    code, _, stderr = run_cli(
        "robot", "new", "--table", template, "-o", out, "--name", "ur10e-mine", "--source", "UR",
        "--convention", "standard", "--length-unit", "m", "--angle-unit", "deg",
    )  # fmt: skip
    assert code == 0, stderr
    assert_same_fk(resolve_robot(str(out)), load_robot("ur10e"))
    before = template.read_text()
    code, _, stderr = run_cli("robot", "new", "--template", template)
    assert code == 2 and "exists; not overwritten" in stderr and template.read_text() == before


@pytest.mark.parametrize(
    ("table", "flags", "message"),
    [
        (metres(KR210_STANDARD), ("--length-unit", "mm"), "that is a robot in metres; use --length-unit m"),
        (KR210_STANDARD, ("--length-unit", "m"), "that is a robot in mm; use --length-unit mm"),
        (KR210_STANDARD, ("--angle-unit", "rad"), "those are degrees; use --angle-unit deg"),
        (
            KR210_RADIANS,
            ("--angle-unit", "deg"),
            "those are radians; use --angle-unit rad",
        ),
        (
            KR210_STANDARD.replace("350,350,-1", "350,350,2", 1),
            (),
            "row 4, column direction: must be 1 or -1",
        ),
        (KR210_STANDARD.replace("1150,0,0", "1150,x,0"), (), "row 2, column alpha: not a number ('x')"),
        (KR210_STANDARD.replace("-140,-5", "-5,-140"), (), "row 2, column q_min: -5 is not below q_max -140"),
        (
            KR210_STANDARD.replace("0,0,215", "80,0,215"),
            ("--convention", "standard"),
            "row 6: standard DH a_6 = 80",
        ),
        (KR210_STANDARD.replace("theta_offset", "theta"), (), "header: unknown column 'theta'"),
        ("a,alpha,d,theta_offset,q_min,q_max\n", (), "no rows"),
    ],
)  # fmt: skip
def test_bad_tables_are_refused_naming_row_and_column_and_nothing_is_written(
    tmp_path: Path, table: str, flags: tuple[str, ...], message: str
) -> None:
    out = tmp_path / "robot.json"
    out.write_text("old content")
    code, _, stderr, out = new(tmp_path, table, *flags)
    assert code == 2
    assert message in " ".join(stderr.split()), stderr
    assert out.read_text() == "old content"


def test_new_without_its_options_says_which_are_missing(tmp_path: Path) -> None:
    code, _, stderr = run_cli("robot", "new", "--table", tmp_path / "t.csv")
    assert code == 2 and "missing -o, --name, --source" in stderr


def test_validate_reports_geometry_and_the_identifiable_set() -> None:
    code, stdout, stderr = run_cli("robot", "validate", "kuka-kr210-r2700", "--json")
    assert code == 0, stderr
    report = json.loads(stdout)
    assert report["spherical_wrist"] and report["closed_form_ik"]
    assert report["parallel_axes"] == [[2, 3]]
    assert report["directions"] == [-1, 1, 1, -1, 1, -1]
    assert abs(report["reach_mm"] - 2700) < 30  # KUKA states 2700 mm to the wrist centre
    fixed = {f["name"]: f["reason"] for f in report["fixed"]}
    assert "parallel" in fixed["d3"] and "T_S_B" in fixed["d1"] and "c_E" in fixed["d6"]
    assert len(report["identified"]) == report["rank"] == 27  # modified DH and the tilt β2
    code, text, _ = run_cli("robot", "validate", "ur10e", "--json")
    ur = json.loads(text)
    assert code == 0 and not ur["spherical_wrist"] and ur["parallel_axes"] == [[2, 3], [3, 4]]


def test_validate_flags_a_robot_in_metres_declared_as_mm(tmp_path: Path) -> None:
    data = load_robot("kuka-kr210-r2700").to_dict()
    for row in data["rows"]:
        row["a_mm"] /= 1000.0
        row["d_mm"] /= 1000.0
    data["metadata"] = {"source": "typed in metres by mistake"}
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(data))
    code, stdout, _ = run_cli("robot", "validate", path, "--json")
    check = json.loads(stdout)
    assert code == 1 and not check["plausible"] and check["reach_mm"] < 3.0
    assert any("lengths in metres declared as mm?" in w for w in check["warnings"])


def test_show_prints_the_table_and_the_zero_flange_in_the_users_units() -> None:
    code, stdout, stderr = run_cli(
        "robot", "show", "kuka-kr210-r2700", "--length-unit", "m", "--angle-unit", "rad", "--json"
    )
    assert code == 0, stderr
    view = json.loads(stdout)
    assert view["rows"][2]["a"] == pytest.approx(1.15) and view["rows"][1]["alpha"] == pytest.approx(
        -np.pi / 2
    )
    np.testing.assert_allclose(np.array(view["T_B_E_zero"])[:3, 3], [2.915, 0.0, 0.634], atol=1e-12)
    code, text, _ = run_cli("robot", "show", "kuka-kr210-r2700")
    assert code == 0 and "position  2915 0 634" in text and "outside the joint limits" in text
    code, stdout, _ = run_cli("robot", "show", "kuka-kr210-r2700", "--json")  # mm, deg
    view = json.loads(stdout)
    T, axes, points = (
        np.array(view[k]) for k in ("T_B_E_zero", "positive_turn_axes_zero", "axis_points_zero")
    )
    assert code == 0 and not view["zero_within_limits"] and view["length_unit"] == "mm"
    np.testing.assert_allclose(T[:3, 3], [2915.0, 0.0, 634.0], atol=1e-9)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)
    # KUKA's A1 turns clockwise seen from above; A4 and A6 about −x along the arm.
    np.testing.assert_allclose(axes[[0, 3, 5]], [[0, 0, -1], [-1, 0, 0], [-1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(points[0], [0.0, 0.0, 675.0], atol=1e-9)
    np.testing.assert_allclose(points[5], [2915.0, 0.0, 634.0], atol=1e-9)


def test_a_robot_file_with_a_bad_direction_is_refused_naming_the_field(tmp_path: Path) -> None:
    data = load_robot("ur10e").to_dict()
    data["rows"][3]["direction"] = 2
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    code, _, stderr = run_cli("robot", "validate", path)
    assert code == 2 and "rows[3].direction" in stderr


def test_unknown_robot_is_refused_with_both_kinds_named() -> None:
    code, _, stderr = run_cli("robot", "show", "kr-nonesuch")
    assert code == 2 and "neither a built-in model" in stderr


def test_list_names_every_built_in_robot_with_its_source() -> None:
    code, stdout, _ = run_cli("robot", "list", "--json")
    assert code == 0
    entries = json.loads(stdout)
    assert [e["name"] for e in entries] == available_robots()
    assert all(e["source"] and e["reach_mm"] and e["repeatability_mm"] for e in entries)


# ---- URDF import ------------------------------------------------------------------------------

JOINT = (
    '<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{limit}</joint>'
)


def urdf_text(joints: list[tuple[str, str, str, str, str, str, str]], extra: str = "") -> str:
    """A URDF of (name, type, parent, child, xyz m, rpy rad, axis) joints; links from the names."""
    links = {j[2] for j in joints} | {j[3] for j in joints}
    parts = ['<?xml version="1.0"?>\n<robot name="kr210-urdf">']
    parts += [f'<link name="{lk}"/>' for lk in sorted(links)]
    for name, kind, parent, child, xyz, rpy, axis in joints:
        limit = '<limit lower="-3" upper="3" effort="0" velocity="1"/>' if kind == "revolute" else ""
        parts.append(
            JOINT.format(
                name=name, kind=kind, parent=parent, child=child, xyz=xyz, rpy=rpy, axis=axis, limit=limit
            )
        )
    return "\n".join(parts) + extra + "\n</robot>\n"


# ROS-Industrial's kr210r2700extra layout (metres), with a side frame on the base and tool0.
KR210_URDF = [
    ("joint_a1", "revolute", "base_link", "link_1", "0 0 0.675", "0 0 0", "0 0 -1"),
    ("joint_a2", "revolute", "link_1", "link_2", "0.350 0 0", "0 0 0", "0 1 0"),
    ("joint_a3", "revolute", "link_2", "link_3", "1.150 0 0", "0 0 0", "0 1 0"),
    ("joint_a4", "revolute", "link_3", "link_4", "0 0 -0.041", "0 0 0", "-1 0 0"),
    ("joint_a5", "revolute", "link_4", "link_5", "1.200 0 0", "0 0 0", "0 1 0"),
    ("joint_a6", "revolute", "link_5", "link_6", "0.215 0 0", "0 0 0", "-1 0 0"),
    ("joint_a6-tool0", "fixed", "link_6", "tool0", "0 0 0", f"0 {np.pi / 2!r} 0", "1 0 0"),
    ("base_link-base", "fixed", "base_link", "base", "0 0 0", "0 0 0", "1 0 0"),
]


def import_urdf(tmp_path: Path, text: str, *flags: str) -> tuple[int, str, Path, Path]:
    src, out = tmp_path / "robot.urdf", tmp_path / "robot.json"
    src.write_text(text)
    code, _, stderr = run_cli("robot", "import", "--urdf", src, "-o", out, *flags)
    return code, stderr, src, out


def test_import_urdf_matches_the_urdfs_own_fk(tmp_path: Path) -> None:
    code, stderr, src, out = import_urdf(tmp_path, urdf_text(KR210_URDF))
    assert code == 0, stderr
    assert "6 joints joint_a1, joint_a2" in stderr and "flange 'tool0'" in stderr
    robot = resolve_robot(str(out))
    urdf = yourdfpy.URDF.load(str(src), load_meshes=False)
    for q in uniform_joint_poses(robot, 20, np.random.default_rng(9)):
        urdf.update_cfg(q)
        T = urdf.get_transform("tool0", "base_link").copy()
        T[:3, 3] *= 1000.0
        np.testing.assert_allclose(forward_kinematics(robot, q)[0], T, atol=1e-9, rtol=0)
    assert robot.direction.tolist() == [-1, 1, 1, -1, 1, -1]
    assert_same_fk(robot, load_robot("kuka-kr210-r2700"))


def test_import_urdf_with_a_rotated_base_and_continuous_joints(tmp_path: Path) -> None:
    joints = [
        ("j1", "continuous", "base", "l1", "0.1 0 0.2", "0 0 0.7", "0 0 1"),
        ("j2", "revolute", "l1", "l2", "0.05 0.02 0.1", "0.3 -0.2 0.1", "0 1 0"),
        ("j3", "revolute", "l2", "l3", "0.4 0 0.03", "0 0.5 0", "0.2 1 0.1"),
        ("j4", "revolute", "l3", "flange", "0.3 0.1 0", "1 2 3", "0 0 1"),
    ]
    code, stderr, src, out = import_urdf(tmp_path, urdf_text(joints))
    assert code == 0, stderr
    assert "joint 'j1' is continuous: limits set to ±360°" in stderr
    robot = resolve_robot(str(out))
    urdf = yourdfpy.URDF.load(str(src), load_meshes=False)
    for q in uniform_joint_poses(robot, 20, np.random.default_rng(10)):
        urdf.update_cfg(q)
        T = urdf.get_transform("flange", "base").copy()
        T[:3, 3] *= 1000.0
        np.testing.assert_allclose(forward_kinematics(robot, q)[0], T, atol=1e-9, rtol=0)


@pytest.mark.parametrize(
    ("joints", "message"),
    [
        (
            [*KR210_URDF[:3], ("slide", "prismatic", "link_3", "link_4", "0 0 0", "0 0 0", "1 0 0"),
             *KR210_URDF[4:]],
            "joint 'slide': type 'prismatic'",
        ),
        (
            [*KR210_URDF, ("gripper", "revolute", "link_3", "finger", "0.1 0 0", "0 0 0", "0 1 0")],
            "link 'link_3' branches into joints 'joint_a4', 'gripper'",
        ),
        (
            [*KR210_URDF[:6], (*KR210_URDF[6][:4], "0 0.08 0", *KR210_URDF[6][5:])],
            "joint_a6: the flange origin is 80 mm off this last joint's axis",
        ),
        (
            [*KR210_URDF[:6], ("joint_a6-tool0", "fixed", "link_6", "tool0", "0 0 0", "0 0.5 0", "1 0 0")],
            "joint_a6: the flange z axis is 61.3",
        ),
    ],
)  # fmt: skip
def test_import_refuses_what_modified_dh_cannot_write_naming_the_joint(
    tmp_path: Path, joints, message: str
) -> None:
    code, stderr, _, out = import_urdf(tmp_path, urdf_text(joints))
    assert code == 2
    assert message in " ".join(stderr.split()), stderr
    assert not out.exists()
