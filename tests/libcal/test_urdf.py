"""URDF export with ROS-Industrial names, and the calibration overlay for a vendor package's URDF.

Checked in two third-party URDF libraries (yourdfpy, urchin) against grindcell's forward
kinematics to 1e-9 mm. The vendor package is stood in for by a ROS-Industrial-style URDF of the
KUKA KR 210 R2700 extra written here from KUKA's principal dimensions (link frames parallel to
base_link at the zero reading, A1/A4/A6 turning about −z/−x): the overlay applied to it — by
replacing its joint origins with the YAML's, and by expanding the xacro macro with xacro — gives
the calibrated robot's FK to 1e-9 mm.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import urchin
import xacro
import yaml
import yourdfpy

from libcal import CellModel
from libcal.export import (
    DEFAULT_JOINT_VELOCITY,
    UrdfJoint,
    calibration_overlay,
    cell_urdf,
    overlay_xacro,
    overlay_yaml,
)
from libcal.frames import make_transform, rot_x, rot_y, rot_z
from libcal.kinematics import forward_kinematics
from libcal.planning import uniform_joint_poses
from libcal.robots import load_robot
from libcal.simulation import random_dh_errors

DEG = np.pi / 180

#: The KR 210 R2700 extra as a support package writes it: (name, xyz m, axis, lower°, upper°, °/s).
KR210_PACKAGE = (
    ("joint_a1", (0.0, 0.0, 0.675), (0, 0, -1), -185, 185, 123),
    ("joint_a2", (0.350, 0.0, 0.0), (0, 1, 0), -140, -5, 115),
    ("joint_a3", (1.150, 0.0, 0.0), (0, 1, 0), -120, 155, 112),
    ("joint_a4", (0.0, 0.0, -0.041), (-1, 0, 0), -350, 350, 179),
    ("joint_a5", (1.200, 0.0, 0.0), (0, 1, 0), -125, 125, 172),
    ("joint_a6", (0.215, 0.0, 0.0), (-1, 0, 0), -350, 350, 219),
)
LINKS = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6")


def _package_urdf() -> str:
    parts = ['<robot name="kr210r2700extra">', *(f'<link name="{n}"/>' for n in (*LINKS, "tool0"))]
    for i, (name, xyz, axis, lo, hi, v) in enumerate(KR210_PACKAGE):
        parts.append(
            f'<joint name="{name}" type="revolute"><origin xyz="{" ".join(map(str, xyz))}" rpy="0 0 0"/>'
            f'<parent link="{LINKS[i]}"/><child link="{LINKS[i + 1]}"/>'
            f'<axis xyz="{" ".join(map(str, axis))}"/>'
            f'<limit effort="0" lower="{lo * DEG!r}" upper="{hi * DEG!r}" velocity="{v * DEG!r}"/></joint>'
        )
    parts.append(
        '<joint name="joint_a6-tool0" type="fixed"><parent link="link_6"/><child link="tool0"/>'
        f'<origin xyz="0 0 0" rpy="0 {np.pi / 2!r} 0"/></joint></robot>'
    )
    return "\n".join(parts)


def _package_chain() -> list[UrdfJoint]:
    return [
        UrdfJoint(name, make_transform(np.eye(3), 1000.0 * np.array(xyz)), np.array(axis, float),
                  (lo * DEG, hi * DEG, 0.0, v * DEG))
        for name, xyz, axis, lo, hi, v in KR210_PACKAGE
    ]  # fmt: skip


def _loaders(text: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    """FK functions (link, q) → (4, 4) mm in the root link, of yourdfpy and of urchin."""
    file = tmp_path / "robot.urdf"
    file.write_text(text, encoding="utf-8")
    a = yourdfpy.URDF.load(str(file), load_meshes=False, build_scene_graph=True)
    b = urchin.URDF.load(str(file), lazy_load_meshes=True)
    names = [j.name for j in b.actuated_joints]

    def fk_a(link: str, q: np.ndarray) -> np.ndarray:
        a.update_cfg(dict(zip(names, q, strict=True)))
        T = a.get_transform(link, a.base_link).copy()
        T[:3, 3] *= 1000.0
        return T

    def fk_b(link: str, q: np.ndarray) -> np.ndarray:
        T = b.link_fk(cfg=dict(zip(names, q, strict=True)), link=link).copy()
        T[:3, 3] *= 1000.0
        return T

    return fk_a, fk_b


@pytest.fixture(scope="module")
def kr210_cell() -> tuple[CellModel, CellModel]:
    nominal = load_robot("kuka-kr210-r2700")
    calibrated = nominal.with_errors(random_dh_errors(nominal, np.random.default_rng(7)))
    T_S_B = make_transform(rot_z(np.array(0.3)) @ rot_x(np.array(-0.2)), np.array([-1500.0, 200.0, 900.0]))
    c_E = np.array([12.0, -8.0, 160.0])
    return CellModel(calibrated, T_S_B, c_E), CellModel(nominal, T_S_B, c_E)


@pytest.mark.parametrize("which", ["paper", "kr210", "tilted"])
def test_urdf_has_ros_industrial_frames_and_matches_fk_in_two_parsers(
    which: str, paper: tuple[CellModel, CellModel], kr210_cell: tuple[CellModel, CellModel], tmp_path: Path
) -> None:
    cell = paper[0] if which == "paper" else kr210_cell[0]
    if which == "tilted":  # a calibrated Hayati tilt of axis 3 (β2, 0.04°) goes into joint_3's origin
        beta = np.zeros(6)
        beta[2] = np.deg2rad(0.04)
        cell = CellModel(paper[0].robot.with_tilts(beta), paper[0].T_S_B, paper[0].c_E)
    text = cell_urdf(cell)
    root = ET.fromstring(text)
    links = {el.get("name") for el in root.findall("link")}
    assert {"base_link", "base", "flange", "tool0", "scanner", *(f"link_{i}" for i in range(1, 7))} <= links
    joints = {el.get("name"): el for el in root.findall("joint")}
    for i in range(6):
        lim = joints[f"joint_{i + 1}"].find("limit")
        assert lim is not None
        assert float(lim.get("lower", "")) == cell.robot.joint_limits[i, 0]
        assert float(lim.get("upper", "")) == cell.robot.joint_limits[i, 1]
    speeds = np.deg2rad(cell.robot.metadata["joint_speeds_deg_s"])  # the tilted copy keeps them
    assert float(joints["joint_1"].find("limit").get("velocity", "")) == pytest.approx(speeds[0])  # type: ignore[union-attr]
    fk_a, fk_b = _loaders(text, tmp_path)
    for q in uniform_joint_poses(cell.robot, 8, np.random.default_rng(3)):
        want = forward_kinematics(cell.robot, q)[0]
        for fk in (fk_a, fk_b):
            np.testing.assert_allclose(fk("tool0", q), want, atol=1e-9)
            np.testing.assert_allclose(fk("link_6", q), want, atol=1e-9)
            flange = fk("flange", q)
            np.testing.assert_allclose(flange[:3, 0], want[:3, 2], atol=1e-12)  # x out of the flange
            centre_S = np.linalg.inv(fk("scanner", q)) @ fk("sphere_centre", q)
            np.testing.assert_allclose(centre_S[:3, 3], cell.predict_centres(q)[0], atol=1e-9)
    np.testing.assert_allclose(fk_a("scanner", np.zeros(6)), np.linalg.inv(cell.T_S_B), atol=1e-9)


def test_urdf_velocity_defaults_where_the_robot_file_gives_none(ur10: tuple[CellModel, CellModel]) -> None:
    root = ET.fromstring(cell_urdf(ur10[0]))
    limit = root.find("joint[@name='joint_3']/limit")
    assert limit is not None and float(limit.get("velocity", "")) == DEFAULT_JOINT_VELOCITY
    assert limit.get("effort") == "0"


def _apply(package: str, overlay: str) -> str:
    """The package URDF with each overlay joint's origin replaced (what a user does by hand)."""
    joints = yaml.safe_load(io.StringIO(overlay))["joints"]
    root = ET.fromstring(package)
    for el in root.findall("joint"):
        if el.get("name") in joints:
            origin = el.find("origin")
            assert origin is not None
            origin.set("xyz", " ".join(repr(v) for v in joints[el.get("name")]["origin"]["xyz"]))
            origin.set("rpy", " ".join(repr(v) for v in joints[el.get("name")]["origin"]["rpy"]))
    return ET.tostring(root, encoding="unicode")


def test_overlay_applied_to_the_package_urdf_is_the_calibrated_robot(
    kr210_cell: tuple[CellModel, CellModel], tmp_path: Path
) -> None:
    calibrated, nominal = kr210_cell
    package = _package_urdf()
    chain = _package_chain()
    corrected = calibration_overlay(chain, nominal.robot, calibrated.robot)
    text = overlay_yaml(chain, corrected, calibrated, header=[("calibration", "kr210-cell/v2")])
    doc = yaml.safe_load(text)
    assert set(doc["joints"]) == {j[0] for j in KR210_PACKAGE} and doc["units"]["length"] == "m"
    # The nominal package reproduces the nominal model (the stand-in is the same robot) …
    (tmp_path / "n").mkdir()
    fk_nom, _ = _loaders(package, tmp_path / "n")
    # … and with the overlay, the calibrated one — in both parsers, and the cell URDF agrees.
    (tmp_path / "c").mkdir()
    fk_a, fk_b = _loaders(_apply(package, text), tmp_path / "c")
    (tmp_path / "g").mkdir()
    fk_g, _ = _loaders(cell_urdf(calibrated), tmp_path / "g")
    moved = []
    for q in uniform_joint_poses(nominal.robot, 10, np.random.default_rng(11)):
        np.testing.assert_allclose(fk_nom("tool0", q), forward_kinematics(nominal.robot, q)[0], atol=1e-9)
        want = forward_kinematics(calibrated.robot, q)[0]
        for fk in (fk_a, fk_b, fk_g):
            np.testing.assert_allclose(fk("tool0", q), want, atol=1e-9)
        moved.append(np.linalg.norm(want[:3, 3] - forward_kinematics(nominal.robot, q)[0, :3, 3]))
    assert min(moved) > 0.1  # the calibration changes the robot: the test is not vacuous
    # The correction, composed on the nominal origin, is the calibrated origin.
    for j in chain:
        entry = doc["joints"][j.name]
        T = {k: _from(entry[k]) for k in ("origin", "nominal", "correction")}
        np.testing.assert_allclose(T["nominal"] @ T["correction"], T["origin"], atol=1e-12)
    assert doc["scanner"]["parent"] == "base_link"


def _from(entry: dict[str, list[float]]) -> np.ndarray:
    r, p, y = entry["rpy"]
    return make_transform(
        rot_z(np.array(y)) @ rot_y(np.array(p)) @ rot_x(np.array(r)), 1000.0 * np.array(entry["xyz"])
    )


def test_xacro_macro_expands_to_the_calibrated_joints(
    kr210_cell: tuple[CellModel, CellModel], tmp_path: Path
) -> None:
    calibrated, nominal = kr210_cell
    chain = _package_chain()
    corrected = calibration_overlay(chain, nominal.robot, calibrated.robot)
    (tmp_path / "overlay.yaml").write_text(overlay_yaml(chain, corrected, calibrated), encoding="utf-8")
    (tmp_path / "grindcell_calibration.xacro").write_text(
        overlay_xacro(chain, LINKS[:-1], LINKS[1:]), encoding="utf-8"
    )
    # The package's links and its tool0 joint, the joints from the macro.
    package = ET.fromstring(_package_urdf())
    keep = [
        ET.tostring(el, encoding="unicode")
        for el in package
        if el.get("name", "").startswith(("link", "base", "tool0", "joint_a6-"))
    ]
    top = tmp_path / "cell.urdf.xacro"
    top.write_text(
        '<robot name="cell" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        f'<xacro:include filename="{tmp_path / "grindcell_calibration.xacro"}"/>'
        + "".join(keep)
        + f'<xacro:grindcell_calibrated_joints prefix="" calibration="{tmp_path / "overlay.yaml"}"/></robot>',
        encoding="utf-8",
    )
    doc = xacro.process_file(str(top))
    (tmp_path / "x").mkdir()
    fk_a, fk_b = _loaders(doc.toprettyxml(), tmp_path / "x")
    for q in uniform_joint_poses(nominal.robot, 6, np.random.default_rng(12)):
        want = forward_kinematics(calibrated.robot, q)[0]
        for fk in (fk_a, fk_b):
            np.testing.assert_allclose(fk("tool0", q), want, atol=1e-9)


def test_overlay_refuses_a_urdf_of_another_robot(kr210_cell: tuple[CellModel, CellModel]) -> None:
    calibrated, nominal = kr210_cell
    chain = _package_chain()
    flipped = [*chain[:3], UrdfJoint("joint_a4", chain[3].origin, -chain[3].axis), *chain[4:]]
    with pytest.raises(
        ValueError, match=r"chain: joint 'joint_a4' is not axis 4 of robot 'kuka-kr210-r2700'"
    ):
        calibration_overlay(flipped, nominal.robot, calibrated.robot)
    with pytest.raises(ValueError, match="chain: 5 revolute joints; robot 'kuka-kr210-r2700' has 6"):
        calibration_overlay(chain[:5], nominal.robot, calibrated.robot)
    irb = load_robot("abb-irb6650s")
    with pytest.raises(ValueError, match="joint 'joint_a1' is not axis 1 of robot 'abb-irb6650s'"):
        calibration_overlay(chain, irb, irb)
    with pytest.raises(ValueError, match="chain: joint 'joint_a1' has no limit"):
        overlay_xacro([UrdfJoint("joint_a1", np.eye(4), np.array([0, 0, 1.0]))], ["a"], ["b"])
