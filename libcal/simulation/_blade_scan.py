"""Simulated blade scans: the blade clamped on the flange with an error, ray cast from the scanner.

The scanner sits at the origin of {S} and looks along +z_S; each ray that hits the blade (or the
clamping fixture) inside the measuring range, at an incidence below the limit, returns a point
displaced along the ray by Gaussian noise. Nothing here is shared with the sphere scanner.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from libcal._open3d import add_mesh, raycasting_scene, tensor
from libcal._validation import FloatArray, as_batch, as_transform
from libcal.blade import BladeSpec, Mesh, box_mesh
from libcal.cell import CellModel
from libcal.frames import invert, make_transform, matrix_to_rotvec, rotvec_to_matrix
from libcal.kinematics import forward_kinematics
from libcal.noise import repeatability_sigma
from libcal.volume import MeasurementVolume

#: Measuring range of the simulated blade scanner: an area scanner whose view at 0.9 m is ~0.8 m wide.
BLADE_SCAN_VOLUME = MeasurementVolume(near=500.0, far=1200.0, fov_near=450.0, fov_far=1050.0, aspect=0.6)


@dataclass(frozen=True)
class BladeScanner:
    """An area scanner at the origin of {S} looking along +z_S.

    Attributes
    ----------
    volume : measuring range (frustum) in {S}, mm.
    n_x, n_y : ray grid across the field of view (columns, rows).
    sigma_z : noise along the ray, mm (one σ).
    max_incidence_deg : rays meeting the surface more obliquely than this return nothing.
    """

    volume: MeasurementVolume = field(default_factory=lambda: BLADE_SCAN_VOLUME)
    n_x: int = 400
    n_y: int = 240
    sigma_z: float = 0.02
    max_incidence_deg: float = 75.0

    def __post_init__(self) -> None:
        if self.n_x < 1 or self.n_y < 1 or self.sigma_z < 0 or not 0 < self.max_incidence_deg <= 90:
            raise ValueError(
                "n_x, n_y, sigma_z, max_incidence_deg: need ≥ 1, ≥ 1, ≥ 0, (0, 90]; got "
                f"{self.n_x}, {self.n_y}, {self.sigma_z}, {self.max_incidence_deg}"
            )

    def ray_directions(self) -> FloatArray:
        """Unit ray directions ``(n_x·n_y, 3)`` in {S}, a grid over the far face of the frustum."""
        far = self.volume.far
        hw = float(self.volume.half_width(far))
        x = np.linspace(-hw, hw, self.n_x)
        y = np.linspace(-hw * self.volume.aspect, hw * self.volume.aspect, self.n_y)
        X, Y = np.meshgrid(x, y)
        d = np.stack([X.ravel(), Y.ravel(), np.full(X.size, far)], axis=1)
        return np.asarray(d / np.linalg.norm(d, axis=1, keepdims=True))


@dataclass(frozen=True, eq=False)
class BladeScan:
    """Point clouds of one blade scan, one per robot pose, in {S}.

    Attributes
    ----------
    points_S : (M, 3) mm in {S}, the clouds of all poses concatenated in pose order.
    pose_index : (M,) int, the pose each point was measured at.
    q : (K, n) joint readings reported by the robot at the K poses, rad.
    source : (M,) int, for simulation checks only: 0 blade, 1 fixture, 2 stray point, 3 cell clutter.
    """

    points_S: FloatArray
    pose_index: np.ndarray
    q: FloatArray
    source: np.ndarray

    def cloud(self, k: int) -> FloatArray:
        """The cloud ``(M_k, 3)`` mm in {S} measured at pose ``k``."""
        return np.asarray(self.points_S[self.pose_index == k])


def random_clamping(
    T_E_W_nominal: FloatArray,
    rng: np.random.Generator,
    *,
    max_offset: float = 3.0,
    max_angle_deg: float = 3.0,
) -> FloatArray:
    """The true clamping ``T_E_W`` (4, 4): nominal moved in {W} by a random error.

    The translation is uniform in the cube ±``max_offset`` mm, the rotation has a uniformly random
    axis and an angle uniform in [0, ``max_angle_deg``] degrees.
    """
    T = as_transform(T_E_W_nominal, "T_E_W_nominal")
    axis = rng.normal(size=3)
    angle = np.deg2rad(rng.uniform(0.0, max_angle_deg))
    err = make_transform(
        rotvec_to_matrix(axis / np.linalg.norm(axis) * angle), rng.uniform(-1, 1, 3) * max_offset
    )
    return np.asarray(T @ err)


def clamp_fixture(spec: BladeSpec, standoff: float = 60.0) -> Mesh:
    """The clamping fixture in {E}: an adapter plate from the flange to the root and two jaws.

    The plate fills z_E ∈ [0, standoff]; the jaws grip the root block's ±y faces over its lower
    two thirds (they stand 10 mm proud of it). Both are clutter for registration.
    """
    L, Wd, H = spec.root_length, spec.root_width, spec.root_height
    plate = box_mesh([-0.6 * L, -0.6 * Wd - 25, 0.0], [0.6 * L, 0.6 * Wd + 25, standoff])
    jaw_lo = box_mesh([-0.5 * L, -0.5 * Wd - 25, standoff], [0.5 * L, -0.5 * Wd - 0.5, standoff + 0.66 * H])
    jaw_hi = box_mesh([-0.5 * L, 0.5 * Wd + 0.5, standoff], [0.5 * L, 0.5 * Wd + 25, standoff + 0.66 * H])
    parts = (plate, jaw_lo, jaw_hi)
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    return Mesh(
        np.concatenate([p.vertices for p in parts]),
        np.concatenate([p.faces + o for p, o in zip(parts, offsets, strict=True)]),
    )


def belt_occluder(
    T_T_S: FloatArray, *, width: float = 80.0, reach: float = 150.0, depth: float = 250.0
) -> Mesh:
    """The belt over its contact wheel as clutter in {S}: a box behind the contact point in {T}.

    ``T_T_S`` (4, 4) mm is the belt frame's cell configuration (:func:`libcal.path.default_belt_frame`);
    the box spans ``±width/2`` along the wheel axis x_T, ``±reach`` along the belt's travel y_T and
    ``depth`` behind the contact surface (z_T ∈ [−depth, 0]), all mm.
    """
    T_S_T = invert(as_transform(T_T_S, "T_T_S"))
    box = box_mesh([-0.5 * width, -reach, -depth], [0.5 * width, reach, 0.0])
    return Mesh(box.vertices @ T_S_T[:3, :3].T + T_S_T[:3, 3], box.faces)


def scan_blade(
    true: CellModel,
    q: FloatArray,
    blade_mesh: Mesh,
    T_E_W: FloatArray,
    rng: np.random.Generator,
    *,
    scanner: BladeScanner | None = None,
    fixture_E: Mesh | None = None,
    stray_fraction: float = 0.001,
    repeatability: float = 0.0,
    occluders_S: Mesh | None = None,
) -> BladeScan:
    """Simulate the scan of a clamped blade at joint readings ``q`` ``(K, n)`` rad.

    Parameters
    ----------
    true : the true cell (its robot and ``T_S_B`` place the flange in {S}).
    blade_mesh : the blade in {W}; ``T_E_W`` (4, 4) is its true clamping on the flange.
    rng : draws the noise along the rays, the stray points and the robot's repeatability scatter.
    scanner : the scanner (default :class:`BladeScanner`).
    fixture_E : clutter attached to the flange, in {E} (e.g. :func:`clamp_fixture`); None for none.
    stray_fraction : stray points added uniformly in the measuring range, per returned point.
    repeatability : ISO 9283 RP of the robot, mm: the flange really sits off its reading by an
        isotropic Gaussian offset of that size at each pose.
    occluders_S : clutter fixed in the cell, in {S} (e.g. :func:`belt_occluder`): it hides what
        lies behind it and returns points itself (``source`` 3); None for none.
    """
    sc = scanner if scanner is not None else BladeScanner()
    q = as_batch(q, (true.robot.n_joints,), "q")
    T_E_W = as_transform(T_E_W, "T_E_W")
    T_S_E = true.T_S_B @ forward_kinematics(true.robot, q)
    if repeatability > 0:
        T_S_E[:, :3, 3] += (
            rng.normal(0.0, repeatability_sigma(repeatability), (len(q), 3)) @ true.T_S_B[:3, :3].T
        )
    scene = raycasting_scene(blade_mesh.vertices, blade_mesh.faces)
    if fixture_E is not None:
        add_mesh(scene, (fixture_E.vertices - T_E_W[:3, 3]) @ T_E_W[:3, :3], fixture_E.faces)
    d_S = sc.ray_directions()
    t_occ, cos_occ = np.full(len(d_S), np.inf), np.ones(len(d_S))
    if occluders_S is not None:
        # Fixed in {S} and the rays are too: one cast serves every pose.
        hit = raycasting_scene(occluders_S.vertices, occluders_S.faces).cast_rays(
            tensor(np.concatenate([np.zeros_like(d_S), d_S], axis=1).astype(np.float32))
        )
        t_occ = hit["t_hit"].numpy().astype(np.float64)
        cos_occ = -np.sum(d_S * hit["primitive_normals"].numpy().astype(np.float64), axis=1)
    pts, idx, src = [], [], []
    cos_max = np.cos(np.deg2rad(sc.max_incidence_deg))
    for k, T in enumerate(T_S_E):
        T_W_S = invert(T @ T_E_W)
        d_W = d_S @ T_W_S[:3, :3].T
        rays = np.concatenate([np.broadcast_to(T_W_S[:3, 3], d_W.shape), d_W], axis=1).astype(np.float32)
        hit = scene.cast_rays(tensor(rays))
        t = hit["t_hit"].numpy().astype(np.float64)
        n_W = hit["primitive_normals"].numpy().astype(np.float64)
        cos_inc = -np.sum(d_W * n_W, axis=1)
        label = hit["geometry_ids"].numpy().astype(np.int64).clip(0, 1)
        front = t_occ < t
        t = np.where(front, t_occ, t)
        cos_inc = np.where(front, cos_occ, cos_inc)
        label = np.where(front, 3, label)
        ok = np.isfinite(t)
        p_S = d_S[ok] * t[ok, None]
        z = p_S[:, 2]
        keep = (z >= sc.volume.near) & (z <= sc.volume.far) & (np.abs(cos_inc[ok]) >= cos_max)
        p_S = p_S[keep] + d_S[ok][keep] * rng.normal(0.0, sc.sigma_z, (int(keep.sum()), 1))
        pts.append(p_S)
        src.append(label[ok][keep])
        idx.append(np.full(len(p_S), k))
    points = np.concatenate(pts)
    pose_index = np.concatenate(idx)
    source = np.concatenate(src)
    n_stray = round(stray_fraction * len(points))
    if n_stray:
        stray = sc.volume.sample(n_stray, rng)
        points = np.concatenate([points, stray])
        pose_index = np.concatenate([pose_index, rng.integers(0, len(q), n_stray)])
        source = np.concatenate([source, np.full(n_stray, 2)])
        order = np.argsort(pose_index, kind="stable")
        points, pose_index, source = points[order], pose_index[order], source[order]
    return BladeScan(points_S=points, pose_index=pose_index, q=q, source=source)


def clamping_error(T_E_W_a: FloatArray, T_E_W_b: FloatArray) -> tuple[float, float]:
    """Translation (mm) and rotation angle (rad) of ``inv(a) · b`` for two clampings (4, 4)."""
    D = invert(as_transform(T_E_W_a, "T_E_W_a")) @ as_transform(T_E_W_b, "T_E_W_b")
    return float(np.linalg.norm(D[:3, 3])), float(np.linalg.norm(matrix_to_rotvec(D[:3, :3])))
