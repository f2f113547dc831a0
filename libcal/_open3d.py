"""Open3D at one door: numpy arrays in, tensors and raycasting scenes out (its stubs reject numpy)."""

from __future__ import annotations

from typing import Any

import numpy as np
import open3d as o3d


def tensor(a: np.ndarray) -> Any:
    """An Open3D tensor sharing the layout of ``a`` (made contiguous)."""
    return o3d.core.Tensor(np.ascontiguousarray(a))  # type: ignore[call-overload]


def add_mesh(scene: Any, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Add a triangle mesh (``vertices`` (V, 3) float, ``faces`` (F, 3) int) to a raycasting scene."""
    scene.add_triangles(tensor(vertices.astype(np.float32)), tensor(faces.astype(np.uint32)))


def raycasting_scene(vertices: np.ndarray, faces: np.ndarray) -> Any:
    """A new Open3D raycasting scene holding one triangle mesh."""
    scene = o3d.t.geometry.RaycastingScene()
    add_mesh(scene, vertices, faces)
    return scene
