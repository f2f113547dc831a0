"""Blade meshes and grinding paths: sizes, closed outward surfaces, bad-mesh errors, path frames."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest
from hypothesis import given
from hypothesis import strategies as st

from libcal.blade import (
    AVIATION_SPEC,
    NUCLEAR_SPEC,
    GrindingPath,
    Mesh,
    aviation_blade,
    box_mesh,
    contact_frames,
    nuclear_blade,
    raster_path,
)


def _volume(mesh: Mesh) -> float:
    v = mesh.vertices[mesh.faces]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6)


@pytest.mark.parametrize(("make", "length"), [(nuclear_blade, 900.0), (aviation_blade, 320.0)])
def test_blades_are_closed_outward_and_the_papers_size(make, length) -> None:
    blade = make(n_span=30, n_chord=20)
    assert blade.mesh.extent[2] == pytest.approx(length, abs=1e-9)
    assert blade.mesh.boundary_edge_count() == 0
    assert _volume(blade.mesh) > 0  # faces wind outwards
    assert blade.spec.length == pytest.approx(length)


def test_empty_mesh_is_refused() -> None:
    with pytest.raises(ValueError, match="empty"):
        Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int))


def test_non_manifold_edge_is_refused() -> None:
    v = np.array([[0, 0, 0], [100, 0, 0], [0, 100, 0], [0, -100, 0], [0, 0, 100]], dtype=float)
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])  # edge 0-1 in three faces
    with pytest.raises(ValueError, match="non-manifold"):
        Mesh(v, f)


def test_degenerate_face_is_refused() -> None:
    v = np.array([[0, 0, 0], [100, 0, 0], [200, 0, 0], [0, 100, 0]], dtype=float)
    with pytest.raises(ValueError, match="degenerate"):
        Mesh(v, np.array([[0, 1, 3], [0, 1, 2]]))


@pytest.mark.parametrize("scale", [1000.0, 0.001])
def test_units_off_by_a_thousand_are_detected(scale: float) -> None:
    blade = aviation_blade(n_span=10, n_chord=8)
    with pytest.raises(ValueError, match="factor of 1000"):
        Mesh(blade.mesh.vertices * scale, blade.mesh.faces)


def test_bad_face_indices_name_the_field() -> None:
    box = box_mesh([0, 0, 0], [100, 50, 20])
    with pytest.raises(ValueError, match=r"faces: vertex indices"):
        Mesh(box.vertices, box.faces + 100)
    with pytest.raises(ValueError, match=r"faces: expected integer shape \(F, 3\)"):
        Mesh(box.vertices, box.faces.astype(float))


def test_raster_path_normals_point_out_of_the_blade() -> None:
    blade = nuclear_blade(n_span=80, n_chord=60)
    path = raster_path(NUCLEAR_SPEC, strips_per_side=4, spacing=20.0)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(blade.mesh.vertices.astype(np.float32)),
        o3d.core.Tensor(blade.mesh.faces.astype(np.uint32)),
    )
    outside = path.points + 1.0 * path.normals
    inside = path.points - 1.0 * path.normals
    occ_out = scene.compute_occupancy(o3d.core.Tensor(outside.astype(np.float32))).numpy()
    occ_in = scene.compute_occupancy(o3d.core.Tensor(inside.astype(np.float32))).numpy()
    assert occ_out.max() == 0 and occ_in.min() == 1
    assert set(np.unique(path.side)) == {-1, 1}
    assert np.all(np.diff(path.strip) >= 0) and path.strip.max() == 7
    # Boustrophedon: neighbouring strips run in opposite directions along the span.
    z0 = path.points[path.strip == 0, 2]
    z1 = path.points[path.strip == 1, 2]
    assert z0[-1] > z0[0] and z1[-1] < z1[0]


def test_path_spacing_and_feed() -> None:
    path = raster_path(AVIATION_SPEC, strips_per_side=2, spacing=2.0, feed=15.0)
    seg = np.linalg.norm(np.diff(path.points[path.strip == 0], axis=0), axis=1)
    assert seg.max() < 2.2 and seg.min() > 1.5
    assert np.all(path.feed == 15.0)


@given(
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3),
)
def test_contact_frames_are_right_handed_with_z_along_the_normal(n: list[float], f: list[float]) -> None:
    n_a, f_a = np.array(n), np.array(f)
    if np.linalg.norm(n_a) < 1e-3 or np.linalg.norm(np.cross(n_a, f_a)) < 1e-3 * np.linalg.norm(f_a) + 1e-6:
        return
    T = contact_frames(np.zeros((1, 3)), n_a[None], f_a[None])[0]
    R = T[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(R[:, 2], n_a / np.linalg.norm(n_a))


def test_grinding_path_validation_names_fields() -> None:
    T = np.tile(np.eye(4), (3, 1, 1))
    with pytest.raises(ValueError, match=r"feed: expected shape \(3\)"):
        GrindingPath(T, np.ones(2), np.zeros(3, dtype=int), np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="strip: strip indices must be non-decreasing"):
        GrindingPath(T, np.ones(3), np.array([1, 0, 0]), np.zeros(3, dtype=int))
    bad = T.copy()
    bad[1, :3, :3] *= 2
    with pytest.raises(ValueError, match=r"T_W_P: waypoints \[1\]"):
        GrindingPath(bad, np.ones(3), np.zeros(3, dtype=int), np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="strip_axes: some are parallel"):
        contact_frames(np.zeros((1, 3)), np.array([[0, 0, 1.0]]), np.array([[0, 0, 2.0]]))
