"""Blade-scan simulation: points lie on the clamped blade (or the fixture) in {S}, with the stated noise."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest

from libcal import CellModel
from libcal.blade import nuclear_blade
from libcal.frames import invert, transform_points
from libcal.path import blade_scan_poses, nominal_blade_clamping
from libcal.simulation import BladeScanner, clamp_fixture, clamping_error, random_clamping, scan_blade


def test_scan_points_lie_on_the_clamped_blade_with_sigma_z(paper: tuple[CellModel, CellModel]) -> None:
    true, nominal = paper
    blade = nuclear_blade(n_span=40, n_chord=24)
    rng = np.random.default_rng(0)
    T_E_W = random_clamping(nominal_blade_clamping(), rng)
    q = blade_scan_poses(nominal, blade, nominal_blade_clamping())
    scanner = BladeScanner(n_x=150, n_y=90, sigma_z=0.02)
    scan = scan_blade(true, q, blade.mesh, T_E_W, rng, scanner=scanner, fixture_E=clamp_fixture(blade.spec))
    assert set(np.unique(scan.pose_index)) == set(range(len(q)))
    assert {0, 1, 2} <= set(np.unique(scan.source))
    # Blade points, mapped with the true cell into {W}, sit on the mesh within the noise.
    on_blade = scan.source == 0
    T_W_S = invert(true.T_S_E(q) @ T_E_W)
    p_W = np.concatenate(
        [transform_points(T_W_S[k], scan.cloud(k)[on_blade[scan.pose_index == k]]) for k in range(len(q))]
    )
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(blade.mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(blade.mesh.faces.astype(np.uint32)),
    )
    d = scene.compute_distance(o3d.core.Tensor(p_W.astype(np.float32))).numpy()
    assert np.sqrt(np.mean(d**2)) == pytest.approx(0.02 * 0.8, rel=0.35)  # σ_z along oblique rays
    assert np.all(scan.points_S[:, 2] > 0)  # in front of the scanner


def test_random_clamping_stays_within_its_bounds() -> None:
    rng = np.random.default_rng(1)
    nominal = nominal_blade_clamping()
    for _ in range(20):
        t, a = clamping_error(nominal, random_clamping(nominal, rng, max_offset=2.0, max_angle_deg=1.0))
        assert t <= 2.0 * np.sqrt(3) + 1e-9 and a <= np.deg2rad(1.0) + 1e-12


def test_scanner_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="n_x, n_y, sigma_z"):
        BladeScanner(n_x=0)
