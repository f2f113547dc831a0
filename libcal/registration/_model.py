"""The registration target: a CAD mesh sampled once into clouds and search trees ready for matching."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import small_gicp

from libcal._open3d import fpfh_features, raycasting_scene
from libcal._validation import FloatArray
from libcal.blade import Mesh, sample_surface


@dataclass(frozen=True, eq=False)
class RegistrationModel:
    """A CAD mesh in {W} prepared for :func:`register_points`; build it with :func:`prepare_model`.

    Attributes
    ----------
    mesh : the CAD mesh in {W}, mm.
    points : (M, 3) surface samples in {W}, mm (for the voxel grids and the principal axes).
    scene : Open3D raycasting scene of the mesh shifted by ``-centroid`` (float32 near zero), for
        exact closest points on the CAD faces.
    face_normals : (F, 3) unit outward face normals in {W}.
    spacing : mean sample spacing, mm.
    centroid : (3,) centroid of the surface in {W}, mm.
    axes : (3, 3) principal axes of the surface in {W} as columns, by decreasing extent.
    coarse, coarse_tree : small_gicp cloud (with covariances) and tree on a ``coarse_voxel`` grid.
    medium, medium_tree : the same on a ``medium_voxel`` grid.
    coarse_voxel, medium_voxel : mm.
    feature_points, features : (K, 3) mm in {W} and (K, 33) FPFH descriptors on a
        ``feature_voxel`` grid, for the global search over feature matches.
    feature_voxel : mm.
    """

    mesh: Mesh
    points: FloatArray
    scene: Any
    face_normals: FloatArray
    spacing: float
    centroid: FloatArray
    axes: FloatArray
    coarse: Any
    coarse_tree: Any
    medium: Any
    medium_tree: Any
    coarse_voxel: float
    medium_voxel: float
    feature_points: FloatArray
    features: FloatArray
    feature_voxel: float

    @property
    def size(self) -> float:
        """Bounding-box diagonal of the mesh, mm."""
        return float(np.linalg.norm(self.mesh.extent))


def principal_axes(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centroid (3,) and principal axes (3, 3) (columns, decreasing variance, det +1) of points ``(M, 3)``."""
    c = points.mean(axis=0)
    _, V = np.linalg.eigh(np.cov((points - c).T))
    V = V[:, ::-1].copy()
    if np.linalg.det(V) < 0:
        V[:, 2] *= -1
    return np.asarray(c), np.asarray(V)


def prepare_model(
    mesh: Mesh,
    rng: np.random.Generator,
    *,
    spacing: float = 0.7,
    medium_voxel: float | None = None,
    coarse_voxel: float | None = None,
) -> RegistrationModel:
    """Sample ``mesh`` ({W}, mm) about every ``spacing`` mm and build the matching structures.

    ``rng`` places the surface samples. Done once per CAD model; its time is not part of a scan's
    registration. Voxel sizes in mm, ``spacing < medium_voxel < coarse_voxel``; by default they
    follow the part's size (bounding-box diagonal / 240 and / 96: 4 and 10 mm for a 900 mm blade,
    at least 2 and 5 sample spacings for a small one), and the FPFH grid is diagonal / 50.
    """
    size = float(np.linalg.norm(mesh.extent))
    if medium_voxel is None:
        medium_voxel = max(size / 240.0, 2.0 * spacing)
    if coarse_voxel is None:
        coarse_voxel = max(size / 96.0, 2.5 * medium_voxel)
    if not 0 < spacing < medium_voxel < coarse_voxel:
        raise ValueError(
            "spacing, medium_voxel, coarse_voxel: need 0 < spacing < medium_voxel < coarse_voxel, got "
            f"{spacing}, {medium_voxel}, {coarse_voxel}"
        )
    points, _ = sample_surface(mesh, spacing, rng)
    medium, medium_tree = small_gicp.preprocess_points(points, medium_voxel, num_neighbors=10)
    coarse, coarse_tree = small_gicp.preprocess_points(points, coarse_voxel, num_neighbors=10)
    centroid, axes = principal_axes(points)
    scene = raycasting_scene(mesh.vertices - centroid, mesh.faces)
    feature_voxel = max(size / 50.0, coarse_voxel)
    feature_points, features = fpfh_features(points, feature_voxel)
    return RegistrationModel(
        mesh=mesh,
        points=points,
        scene=scene,
        face_normals=mesh.face_normals,
        spacing=spacing,
        centroid=centroid,
        axes=axes,
        coarse=coarse,
        coarse_tree=coarse_tree,
        medium=medium,
        medium_tree=medium_tree,
        coarse_voxel=coarse_voxel,
        medium_voxel=medium_voxel,
        feature_points=feature_points,
        features=features,
        feature_voxel=feature_voxel,
    )
