import numpy as np
import pytest
import yourdfpy

from libcal import forward_kinematics
from libcal.export import cell_urdf, correct_targets, dh_delta_max, dh_table_csv
from libcal.planning import uniform_joint_poses


def test_urdf_loads_and_matches_the_model_to_1e9(paper, tmp_path) -> None:
    true, _ = paper
    path = tmp_path / "cell.urdf"
    path.write_text(cell_urdf(true))
    urdf = yourdfpy.URDF.load(str(path), load_meshes=False)
    for q in uniform_joint_poses(true.robot, 10, np.random.default_rng(0)):
        urdf.update_cfg(q)
        T = urdf.get_transform("sphere_centre", "scanner").copy()
        T[:3, 3] *= 1000.0  # URDF metres → mm
        np.testing.assert_allclose(T[:3, 3], true.predict_centres(q)[0], atol=1e-9)
        T6 = urdf.get_transform("link_6", "scanner").copy()
        T6[:3, 3] *= 1000.0
        np.testing.assert_allclose(T6, true.T_S_B @ forward_kinematics(true.robot, q)[0], atol=1e-9)


def test_dh_table_lists_every_entry(paper) -> None:
    true, nominal = paper
    text = dh_table_csv(true.robot, nominal.robot)
    lines = text.strip().splitlines()
    assert len(lines) == 1 + 24
    assert lines[1].startswith("1,a_mm,0,0.0006,")
    lengths, angles = dh_delta_max(true.robot, nominal.robot)
    assert lengths == pytest.approx(0.6428) and angles == pytest.approx(0.0102)
    beta = np.zeros(6)
    beta[2] = 2e-4  # a calibrated Hayati tilt of axis 3: listed in its row, after θ_offset
    tilted = dh_table_csv(true.robot.with_tilts(beta), nominal.robot).strip().splitlines()
    assert len(tilted) == 1 + 25 and tilted[13].startswith("3,beta_rad,0,0.0002,2.000000e-04")


def test_corrected_targets_land_on_the_true_robot(paper) -> None:
    true, nominal = paper
    q = uniform_joint_poses(nominal.robot, 300, np.random.default_rng(1))
    desired = forward_kinematics(nominal.robot, q)
    out = correct_targets(true.robot, nominal.robot, desired, q_near=q)
    assert out.reachable.mean() > 0.97
    ok = out.reachable
    reached = forward_kinematics(true.robot, out.q[ok])
    err = np.linalg.norm(reached[:, :3, 3] - desired[ok, :3, 3], axis=1)
    uncorrected = np.linalg.norm(forward_kinematics(true.robot, q)[:, :3, 3] - desired[:, :3, 3], axis=1)
    assert err.max() < 0.01 and np.median(uncorrected) > 1.0
    # The Cartesian command is what the controller's nominal model makes of the corrected joints.
    np.testing.assert_allclose(out.T_B_E_command, forward_kinematics(nominal.robot, out.q), atol=1e-9)
