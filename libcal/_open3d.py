"""Open3D at one door: numpy arrays in, tensors and raycasting scenes out (its stubs reject numpy).

Open3D is imported on first use, not with this module: it costs about half a second (and pulls in
dash, plotly and werkzeug), and most of libcal's users never cast a ray.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np


@cache
def _o3d() -> Any:
    import open3d

    # libcal prints nothing: Open3D's warnings (e.g. RANSAC's "too few correspondences") stay quiet.
    open3d.utility.set_verbosity_level(open3d.utility.VerbosityLevel.Error)
    return open3d


def tensor(a: np.ndarray) -> Any:
    """An Open3D tensor sharing the layout of ``a`` (made contiguous)."""
    return _o3d().core.Tensor(np.ascontiguousarray(a))


def add_mesh(scene: Any, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Add a triangle mesh (``vertices`` (V, 3) float, ``faces`` (F, 3) int) to a raycasting scene."""
    scene.add_triangles(tensor(vertices.astype(np.float32)), tensor(faces.astype(np.uint32)))


def raycasting_scene(vertices: np.ndarray, faces: np.ndarray) -> Any:
    """A new Open3D raycasting scene holding one triangle mesh."""
    scene = _o3d().t.geometry.RaycastingScene()
    add_mesh(scene, vertices, faces)
    return scene


def fpfh_features(points: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """FPFH descriptors (Rusu et al., ICRA 2009) of ``points`` (N, 3) thinned to a ``voxel`` grid.

    Normals from neighbours within 2 voxels, descriptors over 5 voxels. Returns the grid's points
    (M, 3) and their descriptors (M, 33).
    """
    o3d = _o3d()
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points, dtype=np.float64)))
    pc = pc.voxel_down_sample(voxel)
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.0 * voxel, max_nn=30))
    f = o3d.pipelines.registration.compute_fpfh_feature(
        pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5.0 * voxel, max_nn=100)
    )
    return np.asarray(pc.points), np.asarray(f.data).T.copy()


def ransac_on_features(
    source: tuple[np.ndarray, np.ndarray],
    target: tuple[np.ndarray, np.ndarray],
    distance: float,
    max_iterations: int,
    seed: int,
) -> tuple[np.ndarray, float]:
    """``T_target_source`` (4, 4) and its inlier fraction from RANSAC over mutual FPFH matches.

    ``source`` and ``target`` are (points (M, 3), descriptors (M, 33)) of :func:`fpfh_features`;
    ``distance`` the inlier distance (same unit as the points); ``seed`` Open3D's generator's seed.
    """
    o3d = _o3d()
    reg = o3d.pipelines.registration

    def cloud(p: np.ndarray) -> Any:
        return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(p, dtype=np.float64)))

    def feature(f: np.ndarray) -> Any:
        out = reg.Feature()
        out.data = np.ascontiguousarray(f.T, dtype=np.float64)
        return out

    o3d.utility.random.seed(int(seed))
    res = reg.registration_ransac_based_on_feature_matching(
        cloud(source[0]), cloud(target[0]), feature(source[1]), feature(target[1]), True, distance,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(distance)],
        reg.RANSACConvergenceCriteria(max_iterations, 0.999),
    )  # fmt: skip
    return np.asarray(res.transformation), float(res.fitness)
