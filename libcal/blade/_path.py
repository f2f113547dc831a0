"""Grinding paths in {W}: contact frames with feed speeds, and raster strips over both blade sides.

Contact frame {P} of a waypoint: origin at the contact point on the blade surface, z_P the outward
surface normal, x_P the strip's axis (for spanwise strips: the surface tangent towards the tip,
whichever way the strip is run — the order of the waypoints gives the direction of travel),
y_P = z_P × x_P. Keeping x_P fixed on reversed strips keeps the blade's orientation at the belt,
so the robot need not turn the wrist half a revolution between strips.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_array, as_batch
from libcal.blade._generator import BladeSpec, blade_surface_frames

#: Side codes in :attr:`GrindingPath.side`.
SUCTION, PRESSURE = 1, -1
#: The most waypoints :func:`raster_path` builds: every waypoint becomes a robot target with its
#: inverse kinematics, so a request's spacing must not size the work without bound (0.001 mm on
#: the 900 mm blade would be ~11 M waypoints, 1e-300 mm beyond any memory).
MAX_RASTER_WAYPOINTS = 100_000
#: The spanwise range of the raster strips (fractions of the span) by default.
RASTER_S_RANGE = (0.04, 0.96)


def raster_waypoint_count(
    spec: BladeSpec,
    *,
    strips_per_side: int = 8,
    s_range: tuple[float, float] = RASTER_S_RANGE,
    spacing: float = 2.0,
) -> int:
    """How many waypoints :func:`raster_path` makes for these arguments, without building any
    (``spacing`` mm > 0; ``strips_per_side`` ≥ 1)."""
    return 2 * strips_per_side * _points_per_strip(spec, s_range, spacing)


def _points_per_strip(spec: BladeSpec, s_range: tuple[float, float], spacing: float) -> int:
    # A spacing of 5e-324 mm makes the quotient infinite: counted as more than any budget.
    gaps = min((s_range[1] - s_range[0]) * spec.span / spacing, float(2**62))
    return max(2, int(np.ceil(gaps)) + 1)


@dataclass(frozen=True, eq=False)
class GrindingPath:
    """Waypoints of a grinding path in {W}, in execution order.

    Attributes
    ----------
    T_W_P : (N, 4, 4) contact frames {P} in {W}, mm (convention in the module docstring).
    feed : (N,) feed speed of the contact point over the surface towards the next waypoint, mm/s.
    strip : (N,) int, index of the raster strip each waypoint belongs to (non-decreasing).
    side : (N,) int, +1 suction side, −1 pressure side (0 when unknown, e.g. a loaded path).
    """

    T_W_P: FloatArray
    feed: FloatArray
    strip: np.ndarray
    side: np.ndarray

    def __post_init__(self) -> None:
        T = as_batch(self.T_W_P, (4, 4), "T_W_P")
        N = len(T)
        R = T[:, :3, :3]
        err = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(axis=(1, 2))
        if np.any(err > 1e-6) or np.any(np.linalg.det(R) < 0) or not np.allclose(T[:, 3], [0, 0, 0, 1]):
            bad = np.flatnonzero((err > 1e-6) | (np.linalg.det(R) < 0))[:5].tolist()
            raise ValueError(f"T_W_P: waypoints {bad} are not proper rigid transforms")
        feed = as_array(self.feed, (N,), "feed")
        if np.any(feed <= 0):
            raise ValueError(f"feed: must be positive (mm/s), got minimum {feed.min()}")
        strip = np.asarray(self.strip)
        side = np.asarray(self.side)
        for key, arr in (("strip", strip), ("side", side)):
            if arr.shape != (N,) or not np.issubdtype(arr.dtype, np.integer):
                raise ValueError(f"{key}: expected integer shape ({N},), got {arr.dtype} {arr.shape}")
        if np.any(np.diff(strip) < 0):
            raise ValueError("strip: strip indices must be non-decreasing along the path")
        if not np.all(np.isin(side, (-1, 0, 1))):
            raise ValueError("side: entries must be +1 (suction), −1 (pressure) or 0 (unknown)")
        for arr in (T, feed, strip, side):
            arr.setflags(write=False)
        object.__setattr__(self, "T_W_P", T)
        object.__setattr__(self, "feed", feed)
        object.__setattr__(self, "strip", strip.astype(np.int64))
        object.__setattr__(self, "side", side.astype(np.int64))

    def __len__(self) -> int:
        return len(self.T_W_P)

    @property
    def points(self) -> FloatArray:
        """Contact points ``(N, 3)`` mm in {W}."""
        return np.asarray(self.T_W_P[:, :3, 3])

    @property
    def normals(self) -> FloatArray:
        """Outward surface normals ``(N, 3)`` in {W} (z_P)."""
        return np.asarray(self.T_W_P[:, :3, 2])


def contact_frames(points: FloatArray, normals: FloatArray, strip_axes: FloatArray) -> FloatArray:
    """Contact frames ``T_W_P`` ``(N, 4, 4)`` from points, normals and strip axes ``(N, 3)`` in {W}.

    z_P is the unit normal; x_P is the strip axis made orthogonal to it; y_P = z_P × x_P.

    Raises
    ------
    ValueError
        If a strip axis is (nearly) parallel to its normal.
    """
    p = as_batch(points, (3,), "points")
    n = as_array(normals, (len(p), 3), "normals")
    f = as_array(strip_axes, (len(p), 3), "strip_axes")
    z = n / np.linalg.norm(n, axis=1, keepdims=True)
    x = f - np.sum(f * z, axis=1, keepdims=True) * z
    norm = np.linalg.norm(x, axis=1, keepdims=True)
    if np.any(norm < 1e-6 * np.linalg.norm(f, axis=1, keepdims=True)):
        raise ValueError("strip_axes: some are parallel to their surface normals")
    x = x / norm
    T = np.zeros((len(p), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = x, np.cross(z, x), z, p
    T[:, 3, 3] = 1.0
    return T


def raster_path(
    spec: BladeSpec,
    *,
    strips_per_side: int = 8,
    u_range: tuple[float, float] = (0.15, 0.85),
    s_range: tuple[float, float] = RASTER_S_RANGE,
    spacing: float = 2.0,
    feed: float = 20.0,
) -> GrindingPath:
    """Raster strips along the span over the pressure side, then the suction side.

    Each strip is a line of constant chordwise parameter ``u`` (spread evenly over ``u_range``),
    run along the span over ``s_range`` with waypoints about ``spacing`` mm apart; the direction
    alternates strip to strip (boustrophedon); x_P is the spanwise tangent towards the tip on every
    strip (module docstring).

    Parameters
    ----------
    spec : the blade's shape (its surface is evaluated exactly, not its mesh).
    strips_per_side : strips on each side (≥ 1).
    spacing : waypoint spacing along the span, mm.
    feed : feed speed, mm/s, the same at every waypoint.

    Raises
    ------
    ValueError
        A count or speed out of range, or more than :data:`MAX_RASTER_WAYPOINTS` waypoints
        (:func:`raster_waypoint_count`), refused before any is built.
    """
    if strips_per_side < 1 or spacing <= 0 or feed <= 0:
        raise ValueError(
            f"strips_per_side, spacing, feed: need ≥ 1, > 0, > 0; got {strips_per_side}, {spacing}, {feed}"
        )
    count = raster_waypoint_count(spec, strips_per_side=strips_per_side, s_range=s_range, spacing=spacing)
    if count > MAX_RASTER_WAYPOINTS:
        raise ValueError(
            f"spacing: {spacing} mm over {2 * strips_per_side} strips of the {spec.span:g} mm span "
            f"makes {count} waypoints; at most {MAX_RASTER_WAYPOINTS}"
        )
    n_pts = _points_per_strip(spec, s_range, spacing)
    s_line = np.linspace(*s_range, n_pts)
    frames, strips, sides = [], [], []
    k = 0
    for side in (PRESSURE, SUCTION):
        for u in np.linspace(*u_range, strips_per_side):
            s = s_line if k % 2 == 0 else s_line[::-1]
            p, n, t = blade_surface_frames(spec, np.full(n_pts, side), np.full(n_pts, u), s)
            frames.append(contact_frames(p, n, t))
            strips.append(np.full(n_pts, k))
            sides.append(np.full(n_pts, side))
            k += 1
    T = np.concatenate(frames)
    return GrindingPath(T, np.full(len(T), float(feed)), np.concatenate(strips), np.concatenate(sides))
