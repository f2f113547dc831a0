import numpy as np

from libcal import forward_kinematics
from libcal.frames import matrix_to_rotvec
from libcal.planning import physical_poses
from libcal.simulation import (
    equal_posture_pairs,
    measure_centres,
    paper_dh_errors,
    physical_equal_posture_pairs,
    repeatability_sigma,
)


def test_paper_errors_are_table_ii() -> None:
    d = paper_dh_errors()
    assert d.shape == (24,)
    assert d[2] == 0.6428 and d[12] == 0.3310 and d[23] == 0.0102  # Δa2, Δd1, Δθ6


def test_physical_poses_see_the_sphere_and_hide_no_cap(paper, volume) -> None:
    _, nominal = paper
    q = physical_poses(nominal, volume, 60, np.random.default_rng(1), stem_cone_deg=50.0)
    assert nominal.robot.within_limits(q).all()
    centres = nominal.predict_centres(q)
    assert volume.contains(centres, margin=30.0 - 1e-6).all()
    T_S_E = nominal.T_S_E(q)
    stem = T_S_E[:, :3, 3] - centres  # sphere centre → flange
    away = centres / np.linalg.norm(centres, axis=1, keepdims=True)
    cos = np.sum(stem * away, axis=1) / np.linalg.norm(stem, axis=1)
    assert (cos >= np.cos(np.deg2rad(50.0)) - 1e-9).all()
    # Orientation variety: the flange z axes spread over tens of degrees.
    z = T_S_E[:, :3, 2]
    assert np.degrees(np.arccos(np.clip(z @ z.mean(0) / np.linalg.norm(z.mean(0)), -1, 1))).max() > 30


def test_equal_posture_pairs_keep_orientation(paper, volume) -> None:
    _, nominal = paper
    for pairs in (
        equal_posture_pairs(nominal.robot, 20, np.random.default_rng(2)),
        physical_equal_posture_pairs(nominal, volume, 10, np.random.default_rng(3)),
    ):
        T1 = forward_kinematics(nominal.robot, pairs[:, 0])
        T2 = forward_kinematics(nominal.robot, pairs[:, 1])
        angle = np.linalg.norm(matrix_to_rotvec(np.swapaxes(T1[:, :3, :3], 1, 2) @ T2[:, :3, :3]), axis=1)
        assert angle.max() < 1e-6
        assert (np.linalg.norm(T1[:, :3, 3] - T2[:, :3, 3], axis=1) > 19.9).all()


def test_measurement_noise_has_the_stated_size(paper, paper_poses) -> None:
    true, _ = paper
    q = np.repeat(paper_poses[:1], 20000, axis=0)
    rng = np.random.default_rng(4)
    c = measure_centres(true, q, rng, centre_sigma=0.015, repeatability=0.11)
    expected = np.hypot(0.015, repeatability_sigma(0.11))
    np.testing.assert_allclose(c.std(axis=0), expected, rtol=0.03)
    # ISO 9283: RP = mean + 3 std of the distance to the mean position (robot part alone).
    r = measure_centres(true, q, rng, repeatability=0.11)
    dist = np.linalg.norm(r - r.mean(0), axis=1)
    np.testing.assert_allclose(dist.mean() + 3 * dist.std(), 0.11, rtol=0.03)
