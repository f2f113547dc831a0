"""Triangle meshes in {W}: the frozen :class:`Mesh` and the checks that catch bad CAD input."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array

#: A part whose bounding-box diagonal is above this (mm) is taken to be in µm (or mm read as m ×1000).
LARGEST_PLAUSIBLE_MM = 20_000.0
#: A part whose bounding-box diagonal is below this (mm) is taken to be in metres.
SMALLEST_PLAUSIBLE_MM = 5.0


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh, validated on construction.

    Attributes
    ----------
    vertices : (V, 3) float64, mm, in the part's frame ({W} for a blade).
    faces : (F, 3) int64 vertex indices, counter-clockwise seen from outside (normals outwards).

    Raises
    ------
    ValueError
        If the mesh is empty, indices are out of range, a face is degenerate (zero area or a
        repeated vertex), an edge is shared by more than two faces (non-manifold), or the size says
        the units are not mm (bounding-box diagonal above :data:`LARGEST_PLAUSIBLE_MM` or below
        :data:`SMALLEST_PLAUSIBLE_MM`: a factor of 1000 off).
    """

    vertices: FloatArray
    faces: np.ndarray

    def __post_init__(self) -> None:
        raw = np.asarray(self.vertices, dtype=np.float64)
        f = np.asarray(self.faces)
        if raw.size == 0 or f.size == 0:
            raise ValueError(f"mesh: empty (vertices {raw.shape}, faces {f.shape}); expected V ≥ 3, F ≥ 1")
        v = as_array(raw, (None, 3), "vertices")
        if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
            raise ValueError(f"faces: expected integer shape (F, 3), got {f.dtype} {f.shape}")
        f = f.astype(np.int64)
        if f.min() < 0 or f.max() >= len(v):
            raise ValueError(
                f"faces: vertex indices must lie in [0, {len(v) - 1}], got [{f.min()}, {f.max()}]"
            )
        _check_faces(v, f)
        _check_units(v)
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)

    @property
    def face_normals(self) -> FloatArray:
        """Unit outward face normals ``(F, 3)``."""
        n = _face_cross(self.vertices, self.faces)
        return np.asarray(n / np.linalg.norm(n, axis=1, keepdims=True))

    @property
    def face_areas(self) -> FloatArray:
        """Face areas ``(F,)`` mm²."""
        return np.asarray(0.5 * np.linalg.norm(_face_cross(self.vertices, self.faces), axis=1))

    @property
    def extent(self) -> FloatArray:
        """Bounding-box size ``(3,)`` mm along x, y, z of the mesh frame."""
        return np.asarray(self.vertices.max(axis=0) - self.vertices.min(axis=0))

    def boundary_edge_count(self) -> int:
        """Number of edges used by exactly one face (0 for a closed surface)."""
        _, counts = _edge_counts(self.faces)
        return int(np.sum(counts == 1))


def _face_cross(v: FloatArray, f: np.ndarray) -> FloatArray:
    return np.asarray(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]))


def _edge_counts(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(edges, axis=0, return_counts=True)


def _check_faces(v: FloatArray, f: np.ndarray) -> None:
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    cross = np.linalg.norm(_face_cross(v, f), axis=1)
    scale = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    degenerate = repeated | (cross <= 1e-12 * max(scale, 1e-300) ** 2)
    if np.any(degenerate):
        first = np.flatnonzero(degenerate)[:5].tolist()
        raise ValueError(
            f"faces: {int(degenerate.sum())} degenerate face(s) (zero area or repeated vertex), e.g. {first}"
        )
    edges, counts = _edge_counts(f)
    bad = counts > 2
    if np.any(bad):
        raise ValueError(
            f"faces: {int(bad.sum())} non-manifold edge(s) shared by more than two faces, "
            f"e.g. vertices {edges[bad][0].tolist()} in {int(counts[bad][0])} faces"
        )


def _check_units(v: FloatArray) -> None:
    diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    if diag > LARGEST_PLAUSIBLE_MM:
        raise ValueError(
            f"vertices: bounding-box diagonal {diag:.4g} mm is implausibly large for a blade; "
            "units look wrong by a factor of 1000 (µm, or the file is in mm but was scaled ×1000) — "
            "give vertices in mm"
        )
    if diag < SMALLEST_PLAUSIBLE_MM:
        raise ValueError(
            f"vertices: bounding-box diagonal {diag:.4g} mm is implausibly small for a blade; "
            "units look wrong by a factor of 1000 (the file is probably in metres) — give vertices in mm"
        )


def sample_surface(mesh: Mesh, spacing: float, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
    """Points uniformly over the surface, about one per ``spacing``² mm², with their face normals.

    Returns
    -------
    points : (M, 3) mm in the mesh frame.
    normals : (M, 3) unit outward normals of the faces the points lie on.
    """
    if spacing <= 0:
        raise ValueError(f"spacing: must be positive (mm), got {spacing}")
    areas = mesh.face_areas
    n = max(1, int(np.ceil(areas.sum() / spacing**2)))
    face = rng.choice(len(areas), size=n, p=areas / areas.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    w = np.stack([1 - s, s * (1 - r2), s * r2], axis=1)
    tri = mesh.vertices[mesh.faces[face]]
    return np.asarray(np.einsum("nk,nkj->nj", w, tri)), mesh.face_normals[face]
