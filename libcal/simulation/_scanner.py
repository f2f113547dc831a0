"""A simulated laser scanner at the origin of {S}, looking along +z_S, scanning the criterion sphere.

The scene is the criterion sphere on its stem and magnetic chuck (the seed paper's Fig. 3: sphere,
"magnetic sucker"), given in {S} by the sphere centre and the unit stem direction (from the sphere
centre towards the flange). Rays from the sensor are cast against the sphere, the stem cylinder
and the chuck cylinder; the nearest hit is what the sensor sees, so occlusion and "only the cap
facing the scanner" follow from the geometry. A hit is kept when its incidence angle is below
``max_incidence`` and it lies inside the :class:`~libcal.volume.MeasurementVolume`.

Noise follows the seed paper's Section IV (Cognex DS1000): along the viewing ray a Gaussian σ that
grows linearly with depth from 0.007 mm (near) to 0.040 mm (far) ("resolution Z"); across it, a
sampling pitch of 0.07–0.15 mm ("resolution X") with a lateral Gaussian jitter of a fraction of the
pitch (1/√12 by default, as for quantisation to the pitch). Then random dropouts, and stray
outliers: measurements replaced by spikes displaced along their ray.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_array
from libcal.volume import MeasurementVolume


class ScanLabel(IntEnum):
    """What a simulated point is a measurement of."""

    SPHERE = 0
    STEM = 1
    CHUCK = 2
    OUTLIER = 3


@dataclass(frozen=True)
class SphereTarget:
    """The criterion sphere and its mounting, in mm.

    Attributes
    ----------
    radius : the sphere (the seed's criterion: 60 mm diameter).
    stem_radius, stem_length : the stem cylinder, from the sphere centre along the stem direction
        to the chuck's face.
    chuck_radius, chuck_length : the magnetic chuck, a cylinder beyond the stem on the same axis.
    """

    radius: float = 30.0
    stem_radius: float = 6.0
    stem_length: float = 45.0
    chuck_radius: float = 22.0
    chuck_length: float = 30.0

    def __post_init__(self) -> None:
        sizes = (self.radius, self.stem_radius, self.stem_length, self.chuck_radius, self.chuck_length)
        if min(sizes) <= 0:
            raise ValueError(f"SphereTarget: all sizes must be positive mm, got {sizes}")
        if self.stem_radius >= self.radius or self.stem_length <= self.radius:
            raise ValueError("SphereTarget: the stem must be thinner and longer than the radius")


@dataclass(frozen=True)
class LaserScanner:
    """The sensor: measurement volume, noise and sampling (seed paper Section IV, Cognex DS1000).

    Attributes
    ----------
    volume : the measurement volume in {S}.
    sigma_z_near, sigma_z_far : mm, σ along the viewing ray at the volume's near and far depth
        (linear in between, clamped outside).
    pitch_near, pitch_far : mm, lateral sampling pitch at the near and far depth.
    lateral_sigma_fraction : lateral Gaussian jitter σ as a fraction of the local pitch.
    max_incidence : rad, hits whose surface normal is further than this from the reversed ray
        return no measurement.
    dropout : probability that a valid hit returns no measurement.
    outlier_fraction : fraction of the measurements replaced by spikes along their ray.
    spike_range : mm, (min, max) size of a spike's displacement (random sign).
    """

    volume: MeasurementVolume = field(default_factory=MeasurementVolume)
    sigma_z_near: float = 0.007
    sigma_z_far: float = 0.040
    pitch_near: float = 0.07
    pitch_far: float = 0.15
    lateral_sigma_fraction: float = float(1.0 / np.sqrt(12.0))
    max_incidence: float = float(np.deg2rad(75.0))
    dropout: float = 0.02
    outlier_fraction: float = 0.005
    spike_range: tuple[float, float] = (0.3, 5.0)

    def __post_init__(self) -> None:
        if min(self.sigma_z_near, self.sigma_z_far, self.lateral_sigma_fraction) < 0:
            raise ValueError("sigma_z_near, sigma_z_far, lateral_sigma_fraction: must be >= 0")
        if min(self.pitch_near, self.pitch_far) <= 0:
            raise ValueError("pitch_near, pitch_far: must be positive mm")
        if not 0 < self.max_incidence <= np.pi / 2:
            raise ValueError(f"max_incidence: expected rad in (0, π/2], got {self.max_incidence}")
        if not (0 <= self.dropout < 1 and 0 <= self.outlier_fraction < 1):
            raise ValueError("dropout, outlier_fraction: expected fractions in [0, 1)")
        if not 0 <= self.spike_range[0] <= self.spike_range[1]:
            raise ValueError(f"spike_range: expected 0 <= min <= max mm, got {self.spike_range}")

    def _along_depth(self, z: FloatArray, near_value: float, far_value: float) -> FloatArray:
        v = self.volume
        t = np.clip((np.asarray(z, dtype=np.float64) - v.near) / (v.far - v.near), 0.0, 1.0)
        return np.asarray(near_value + t * (far_value - near_value))

    def sigma_z(self, z: FloatArray) -> FloatArray:
        """σ (mm) along the viewing ray at depths ``z`` (mm, any shape)."""
        return self._along_depth(z, self.sigma_z_near, self.sigma_z_far)

    def pitch(self, z: FloatArray) -> FloatArray:
        """Lateral sampling pitch (mm) at depths ``z`` (mm, any shape)."""
        return self._along_depth(z, self.pitch_near, self.pitch_far)


@dataclass(frozen=True, eq=False)
class ScanCloud:
    """A simulated scan.

    Attributes
    ----------
    points : (M, 3) mm in {S} (for a sweep: at the reference pose, see :func:`scan_sweep`).
    labels : (M,) int8, a :class:`ScanLabel` per point.
    """

    points: FloatArray
    labels: np.ndarray

    def __post_init__(self) -> None:
        self.points.setflags(write=False)
        self.labels.setflags(write=False)

    def of(self, label: ScanLabel) -> FloatArray:
        """The points ``(K, 3)`` mm carrying ``label``."""
        return np.asarray(self.points[self.labels == label], dtype=np.float64)


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.asarray(np.einsum("ij,ij->i", a, b), dtype=np.float64)


def _hit_sphere(o: FloatArray, d: FloatArray, c: FloatArray, R: float) -> tuple[FloatArray, ...]:
    """Nearest hit distance ``(M,)`` (inf if none) and outward normal ``(M, 3)`` on a sphere."""
    w = o - c
    b = _dot(d, w)
    disc = b * b - (_dot(w, w) - R * R)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    t = np.where((disc >= 0) & (t > 0), t, np.inf)
    n = (w + np.where(np.isfinite(t), t, 0.0)[:, None] * d) / R
    return t, n


def _hit_cylinder(
    o: FloatArray, d: FloatArray, base: FloatArray, axis: FloatArray, radius: float, length: float
) -> tuple[FloatArray, ...]:
    """Nearest hit ``(M,)`` (inf if none) and outward normal ``(M, 3)`` on a closed cylinder.

    The cylinder runs from ``base`` along the unit ``axis`` for ``length``; rays start outside it.
    """
    w = o - base
    da, wa = np.einsum("ij,j->i", d, axis), np.einsum("ij,j->i", w, axis)
    dp, wp = d - da[:, None] * axis, w - wa[:, None] * axis
    A, B, C = _dot(dp, dp), _dot(dp, wp), _dot(wp, wp) - radius**2
    disc = B * B - A * C
    safe_A = np.where(A > 1e-12, A, 1.0)
    t_side = (-B - np.sqrt(np.maximum(disc, 0.0))) / safe_A
    s_side = wa + t_side * da
    ok = (disc >= 0) & (A > 1e-12) & (t_side > 0) & (s_side >= 0) & (s_side <= length)
    t_best = np.where(ok, t_side, np.inf)
    n_best = (wp + t_side[:, None] * dp) / radius
    safe_da = np.where(np.abs(da) > 1e-12, da, 1.0)
    for s_cap, sign in ((0.0, -1.0), (length, 1.0)):
        t_cap = (s_cap - wa) / safe_da
        radial = wp + t_cap[:, None] * dp
        ok = (np.abs(da) > 1e-12) & (t_cap > 0) & (_dot(radial, radial) <= radius**2)
        better = ok & (t_cap < t_best)
        t_best = np.where(better, t_cap, t_best)
        n_best = np.where(better[:, None], sign * axis, n_best)
    return t_best, n_best


def _cast(
    o: FloatArray, d: FloatArray, centre: FloatArray, stem: FloatArray, target: SphereTarget
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Nearest hit distance ``(M,)`` (inf if none), outward normal ``(M, 3)`` and label ``(M,)``."""
    hits = [
        _hit_sphere(o, d, centre, target.radius),
        _hit_cylinder(o, d, centre, stem, target.stem_radius, target.stem_length),
        _hit_cylinder(
            o,
            d,
            centre + target.stem_length * stem,
            stem,
            target.chuck_radius,
            target.chuck_length,
        ),
    ]
    t_all = np.stack([h[0] for h in hits])
    which = np.argmin(t_all, axis=0)
    rows = np.arange(len(d))
    normals = np.stack([h[1] for h in hits])[which, rows]
    labels = np.array([ScanLabel.SPHERE, ScanLabel.STEM, ScanLabel.CHUCK], dtype=np.int8)[which]
    return t_all[which, rows], normals, labels


def _footprint_corners(centre: FloatArray, stem: FloatArray, target: SphereTarget) -> FloatArray:
    """(24, 3) mm: bounding-box corners of the sphere, stem and chuck in {S}."""
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    L_s, L_c = target.stem_length, target.chuck_length
    boxes = [
        (centre, np.full(3, target.radius)),
        (centre + 0.5 * L_s * stem, np.abs(0.5 * L_s * stem) + target.stem_radius),
        (centre + (L_s + 0.5 * L_c) * stem, np.abs(0.5 * L_c * stem) + target.chuck_radius),
    ]
    return np.concatenate([m + signs * h for m, h in boxes])


def _tangent_range(corners: FloatArray, limit: float) -> tuple[FloatArray, FloatArray] | None:
    """(lo, hi) of ``x/z, y/z`` over the corners in front of the sensor, clipped to ±limit."""
    front = corners[corners[:, 2] > 1e-6]
    if len(front) == 0:
        return None
    tan = front[:, :2] / front[:, 2:3]
    return np.maximum(tan.min(axis=0), -limit), np.minimum(tan.max(axis=0), limit)


def _measure_rays(
    scanner: LaserScanner,
    o: FloatArray,
    d: FloatArray,
    shift: FloatArray,
    error: FloatArray,
    centre: FloatArray,
    stem: FloatArray,
    target: SphereTarget,
    rng: np.random.Generator,
    lateral_axes: FloatArray,
) -> tuple[ScanCloud, np.ndarray]:
    """Cast rays (origins ``o``, unit directions ``d`` in the scene frame), keep the valid hits,
    add noise, dropouts and spikes. ``shift`` ``(M, 3)`` maps scene points into the sensor's frame
    at the time of the ray (zero for a snapshot), ``error`` ``(M, 3)`` is the part of it that the
    returned points keep (the uncompensated motion); ``lateral_axes`` ``(M, k, 3)`` are the noise
    directions across the ray. Also returns the indices ``(K,)`` of the rays the points come from."""
    t, n, labels = _cast(o, d, centre, stem, target)
    hit = np.isfinite(t)
    hit[hit] &= -_dot(d[hit], n[hit]) >= np.cos(scanner.max_incidence)
    p = o + np.where(hit, t, 0.0)[:, None] * d
    hit[hit] &= scanner.volume.contains(p[hit] + shift[hit])
    hit &= rng.random(len(hit)) >= scanner.dropout
    kept = np.flatnonzero(hit)
    depth = (p + shift)[hit, 2]
    p, d, labels, lateral_axes = p[hit] + error[hit], d[hit], labels[hit], lateral_axes[hit]
    p = p + (rng.normal(size=len(p)) * scanner.sigma_z(depth))[:, None] * d
    jitter = (
        rng.normal(size=lateral_axes.shape[:2])
        * (scanner.lateral_sigma_fraction * scanner.pitch(depth))[:, None]
    )
    p = p + np.einsum("mk,mkj->mj", jitter, lateral_axes)
    n_out = round(scanner.outlier_fraction * len(p))
    if n_out:
        idx = rng.choice(len(p), n_out, replace=False)
        size = rng.uniform(*scanner.spike_range, size=n_out) * rng.choice([-1.0, 1.0], n_out)
        p[idx] += size[:, None] * d[idx]
        labels[idx] = ScanLabel.OUTLIER
    return ScanCloud(points=p, labels=labels), kept


def _measure(*args: Any) -> ScanCloud:
    """:func:`_measure_rays` without the ray indices."""
    return _measure_rays(*args)[0]


def _check_scene(centre_S: Any, stem_S: Any) -> tuple[FloatArray, FloatArray]:
    c = as_array(centre_S, (3,), "centre_S")
    s = as_array(stem_S, (3,), "stem_S")
    if abs(np.linalg.norm(s) - 1.0) > 1e-6:
        raise ValueError(f"stem_S: expected a unit vector, got norm {np.linalg.norm(s):.6g}")
    return c, s


def _check_scale(pitch_scale: float) -> None:
    if not pitch_scale >= 1.0:
        raise ValueError(f"pitch_scale: expected >= 1 (coarser than the sensor), got {pitch_scale}")


def scan_area(
    centre_S: Any,
    stem_S: Any,
    rng: np.random.Generator,
    *,
    scanner: LaserScanner | None = None,
    target: SphereTarget | None = None,
    pitch_scale: float = 1.0,
) -> ScanCloud:
    """An area snapshot of the criterion sphere: one ray per pixel from the origin of {S}.

    The pixel grid is uniform in ``(x/z, y/z)`` with the scanner's lateral pitch (times
    ``pitch_scale``) at the sphere centre's depth, so the pitch scales with depth as for any
    projective sensor (the DS1000's 0.07 mm at 150 mm and 0.15 mm at 350 mm are nearly
    proportional to depth). At the full pitch a 60 mm sphere gives some 10⁵ points; a
    ``pitch_scale`` of 2–4 keeps tests fast without changing the per-point noise.

    Parameters
    ----------
    centre_S : (3,) mm, the sphere centre in {S}.
    stem_S : (3,) unit vector in {S}, from the sphere centre along the stem towards the flange.
    rng : the generator of all noise, dropouts and outliers.
    scanner : the sensor; ``LaserScanner()`` when None.
    target : the sphere and its mounting; ``SphereTarget()`` when None.
    pitch_scale : ≥ 1, coarsens the pixel grid.

    Returns
    -------
    ScanCloud
        Points (M, 3) mm in {S} and their labels (M,); empty if nothing is in view.

    Raises
    ------
    ValueError
        If ``centre_S`` or ``stem_S`` is not a finite (3,) vector, ``stem_S`` is not unit, or
        ``pitch_scale`` < 1.
    """
    c, s = _check_scene(centre_S, stem_S)
    _check_scale(pitch_scale)
    scanner = LaserScanner() if scanner is None else scanner
    target = SphereTarget() if target is None else target
    vol = scanner.volume
    limit = float(vol.half_width(np.array(vol.near)) / vol.near) * max(vol.aspect, 1.0)
    box = _tangent_range(_footprint_corners(c, s, target), limit)
    if box is None or c[2] <= 0:
        return ScanCloud(points=np.empty((0, 3)), labels=np.empty(0, dtype=np.int8))
    step = float(scanner.pitch(np.array(c[2]))) * pitch_scale / c[2]
    gu = np.arange(box[0][0], box[1][0] + step, step)
    gv = np.arange(box[0][1], box[1][1] + step, step)
    U, V = np.meshgrid(gu, gv)
    d = np.column_stack([U.ravel(), V.ravel(), np.ones(U.size)])
    d /= np.linalg.norm(d, axis=1)[:, None]
    e1 = np.cross(np.array([0.0, 1.0, 0.0]), d)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(d, e1)
    zeros = np.zeros_like(d)
    return _measure(scanner, zeros, d, zeros, zeros, c, s, target, rng, np.stack([e1, e2], axis=1))


def scan_sweep(
    centre_S: Any,
    stem_S: Any,
    rng: np.random.Generator,
    *,
    direction: Any = (0.0, 1.0, 0.0),
    step: float | None = None,
    margin: float = 2.0,
    path_sigma: float = 0.0,
    scanner: LaserScanner | None = None,
    target: SphereTarget | None = None,
    pitch_scale: float = 1.0,
) -> ScanCloud:
    """A line-profile sweep: the laser plane ``y_S = 0`` profiles the sphere as the robot moves it.

    **How the cloud is tied to a robot pose.** The robot carries the sphere along a straight line:
    at motion parameter ``s`` (mm) the sphere centre is at ``centre_S + s·direction``. The cloud
    is expressed at the *reference pose* ``s = 0``, where the centre is ``centre_S``: each profile
    taken at ``s_k`` is shifted back by the known ``−s_k·direction`` (encoder / robot-position
    compensation), so the robot pose to pair with the cloud (its joint reading ``q_j`` and its
    ``T_B_E(q_j)``) is the one at ``s = 0``. The profiles run over the ``s`` that carry the sphere
    (plus ``margin``) through the laser plane; with ``centre_S`` on the plane (``y_S = 0``) the
    reference pose is the middle of the sweep, the recommended way to record it. Path errors of
    the robot during the move (``path_sigma``, per profile, isotropic) are not compensated and
    distort the cloud, as they would on a real cell.

    Parameters
    ----------
    centre_S : (3,) mm, the sphere centre in {S} at the reference pose.
    stem_S : (3,) unit vector in {S}, from the sphere centre along the stem towards the flange.
    rng : the generator of all noise, dropouts and outliers.
    direction : (3,) unit vector in {S}, the robot's linear motion; it must cross the laser plane
        (``|direction · y_S| ≥ 0.1``).
    step : mm of motion between profiles; the lateral pitch at the centre's depth times
        ``pitch_scale`` when None.
    margin : mm swept beyond the sphere on either side.
    path_sigma : mm, per-profile σ of the uncompensated robot path error.
    scanner : the sensor; ``LaserScanner()`` when None.
    target : the sphere and its mounting; ``SphereTarget()`` when None.
    pitch_scale : ≥ 1, coarsens the points along each profile.

    Returns
    -------
    ScanCloud
        Points (M, 3) mm in {S} at the reference pose and their labels (M,).

    Raises
    ------
    ValueError
        If ``centre_S``, ``stem_S`` or ``direction`` is not a finite (3,) vector, a direction is
        not unit, the motion does not cross the laser plane, or ``step``, ``margin``,
        ``path_sigma`` or ``pitch_scale`` is out of range.
    """
    c, s = _check_scene(centre_S, stem_S)
    v = as_array(direction, (3,), "direction")
    if abs(np.linalg.norm(v) - 1.0) > 1e-6:
        raise ValueError(f"direction: expected a unit vector, got norm {np.linalg.norm(v):.6g}")
    if abs(v[1]) < 0.1:
        raise ValueError(
            f"direction: the motion must cross the laser plane y_S = 0, got |direction·y_S| = "
            f"{abs(v[1]):.3g} < 0.1"
        )
    _check_scale(pitch_scale)
    if step is not None and not step > 0:
        raise ValueError(f"step: expected a positive motion in mm, got {step}")
    if not (margin >= 0 and path_sigma >= 0):
        raise ValueError("margin, path_sigma: must be >= 0 mm")
    scanner = LaserScanner() if scanner is None else scanner
    target = SphereTarget() if target is None else target
    if c[2] <= 0:
        return ScanCloud(points=np.empty((0, 3)), labels=np.empty(0, dtype=np.int8))
    pitch = float(scanner.pitch(np.array(c[2]))) * pitch_scale
    ds = pitch if step is None else step
    reach = target.radius + margin
    s_lo, s_hi = sorted(((-c[1] - reach) / v[1], (-c[1] + reach) / v[1]))
    s_k = np.arange(s_lo, s_hi + ds, ds)
    vol = scanner.volume
    limit = float(vol.half_width(np.array(vol.near)) / vol.near)
    corners = np.concatenate(
        [_footprint_corners(c + s_lo * v, s, target), _footprint_corners(c + s_hi * v, s, target)]
    )
    box = _tangent_range(corners, limit)
    if box is None:
        return ScanCloud(points=np.empty((0, 3)), labels=np.empty(0, dtype=np.int8))
    du = pitch / c[2]
    u = np.arange(box[0][0], box[1][0] + du, du)
    fan = np.column_stack([u, np.zeros_like(u), np.ones_like(u)])
    fan /= np.linalg.norm(fan, axis=1)[:, None]
    across = np.column_stack([fan[:, 2], np.zeros_like(u), -fan[:, 0]])
    path = rng.normal(0.0, path_sigma, size=(len(s_k), 3)) if path_sigma > 0 else np.zeros((len(s_k), 3))
    motion = s_k[:, None] * v + path
    # In the scene frame (the sphere frozen at the reference pose) profile k's rays start at
    # −motion_k; the sensor sees the point shifted by +motion_k, and compensation removes only
    # s_k·direction, so the path error stays in the returned point.
    o = np.repeat(-motion, len(fan), axis=0)
    shift = np.repeat(motion, len(fan), axis=0)
    error = np.repeat(path, len(fan), axis=0)
    d = np.tile(fan, (len(s_k), 1))
    lateral = np.tile(across, (len(s_k), 1))[:, None, :]
    return _measure(scanner, o, d, shift, error, c, s, target, rng, lateral)
