"""Parametric turbine blades in {W}: twisted, tapered airfoil sections stacked along z_W on a root block.

{W}: origin at the centre of the root block's bottom face (the clamping face), z_W up the span,
x_W along the root section's chord (leading edge towards −x), y_W from the pressure towards the
suction side. The airfoil surface is the map (side, u, s) → point, with u ∈ [0, 1] from leading
to trailing edge and s ∈ [0, 1] from the top of the root block to the tip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from libcal._validation import FloatArray
from libcal.blade._airfoil import section_points
from libcal.blade._mesh import Mesh
from libcal.frames import rot_z


@dataclass(frozen=True)
class BladeSpec:
    """Shape of a parametric blade; lengths mm, angles rad; root → tip values vary linearly.

    Attributes
    ----------
    name : str
    span : airfoil length from the top of the root block to the tip, mm.
    root_chord, tip_chord : chord lengths, mm.
    root_thickness, tip_thickness : maximum thickness over chord.
    root_camber, tip_camber : maximum camber over chord.
    camber_at : chord fraction of the maximum camber (also the stacking axis), in (0, 1).
    twist : tip section's rotation about z_W relative to the root section, rad.
    root_length, root_width, root_height : root block size along x_W, y_W, z_W, mm.
    embed : how far the airfoil reaches down into the root block, mm (the two solids overlap).
    """

    name: str
    span: float
    root_chord: float
    tip_chord: float
    root_thickness: float
    tip_thickness: float
    root_camber: float
    tip_camber: float
    twist: float
    root_length: float
    root_width: float
    root_height: float
    camber_at: float = 0.4
    embed: float = 2.0

    def __post_init__(self) -> None:
        for key in ("span", "root_chord", "tip_chord", "root_length", "root_width", "root_height", "embed"):
            if not getattr(self, key) > 0:
                raise ValueError(f"{key}: must be positive (mm), got {getattr(self, key)}")
        if not 0 < self.camber_at < 1:
            raise ValueError(f"camber_at: must lie in (0, 1), got {self.camber_at}")

    @property
    def length(self) -> float:
        """Overall length of the blade along z_W, mm (root block + airfoil)."""
        return self.root_height + self.span


@dataclass(frozen=True, eq=False)
class Blade:
    """A generated blade: its :class:`BladeSpec` and its triangle :class:`Mesh` in {W}."""

    spec: BladeSpec
    mesh: Mesh


def blade_surface(spec: BladeSpec, side: FloatArray, u: FloatArray, s: FloatArray) -> FloatArray:
    """Airfoil surface points ``(..., 3)`` mm in {W} (arguments broadcast).

    Parameters
    ----------
    side : +1 suction side, −1 pressure side.
    u : chordwise parameter, 0 at the leading edge, 1 at the trailing edge.
    s : spanwise parameter, 0 at the top of the root block, 1 at the tip (below 0 inside the block).
    """
    s = np.asarray(s, dtype=np.float64)
    chord = spec.root_chord + s * (spec.tip_chord - spec.root_chord)
    thick = spec.root_thickness + s * (spec.tip_thickness - spec.root_thickness)
    camber = spec.root_camber + s * (spec.tip_camber - spec.root_camber)
    xy = section_points(u, side, chord, thick, camber, spec.camber_at)
    stack = np.stack(np.broadcast_arrays(spec.camber_at * chord, camber * chord), axis=-1)
    xy = xy - stack
    R = rot_z(spec.twist * s)[..., :2, :2]
    xy = np.einsum("...ij,...j->...i", R, xy)
    z = np.broadcast_to(spec.root_height + s * spec.span, xy.shape[:-1])
    return np.concatenate([xy, z[..., None]], axis=-1)


def blade_surface_frames(
    spec: BladeSpec, side: FloatArray, u: FloatArray, s: FloatArray, step: float = 1e-6
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Surface points, unit outward normals and unit spanwise tangents ``(..., 3)`` in {W}.

    The derivatives are central differences of :func:`blade_surface` with parameter step ``step``.
    """
    p = blade_surface(spec, side, u, s)
    u, s = np.asarray(u, dtype=np.float64), np.asarray(s, dtype=np.float64)
    du = blade_surface(spec, side, u + step, s) - blade_surface(spec, side, u - step, s)
    ds = blade_surface(spec, side, u, s + step) - blade_surface(spec, side, u, s - step)
    # Suction side (side +1): u runs LE → TE along +x, s runs up z, so du × ds points to −y: flip.
    n = -np.asarray(side)[..., None] * np.cross(du, ds)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    t = ds / np.linalg.norm(ds, axis=-1, keepdims=True)
    return p, n, t


def _box(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """A closed box: 8 vertices, 12 outward triangles."""
    v = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    f = np.array(
        [
            [0, 2, 1], [1, 2, 3],  # bottom (−z)
            [4, 5, 6], [5, 7, 6],  # top (+z)
            [0, 1, 4], [1, 5, 4],  # −y
            [2, 6, 3], [3, 6, 7],  # +y
            [0, 4, 2], [2, 4, 6],  # −x
            [1, 3, 5], [3, 7, 5],  # +x
        ]
    )  # fmt: skip
    return v, f


def box_mesh(lo: ArrayLike, hi: ArrayLike) -> Mesh:
    """A closed axis-aligned box from corner ``lo`` (3,) to corner ``hi`` (3,) mm, outward faces."""
    v, f = _box(np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64))
    return Mesh(v, f)


def _capped_tube(rings: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Close a stack of rings ``(S, K, 3)`` (counter-clockwise seen from +z) with fan caps at both ends."""
    S, K, _ = rings.shape
    idx = np.arange(S * K).reshape(S, K)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = idx[1:], np.roll(idx[1:], -1, axis=1)
    side = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    bottom_c, top_c = S * K, S * K + 1
    bottom = np.stack([np.full(K, bottom_c), idx[0, np.roll(np.arange(K), -1)], idx[0]], -1)
    top = np.stack([np.full(K, top_c), idx[-1], idx[-1, np.roll(np.arange(K), -1)]], -1)
    v = np.concatenate([rings.reshape(-1, 3), rings[0].mean(axis=0)[None], rings[-1].mean(axis=0)[None]])
    return v, np.concatenate([side, bottom, top])


def make_blade(spec: BladeSpec, *, n_span: int = 120, n_chord: int = 60) -> Blade:
    """The blade's mesh in {W}: the airfoil as a closed tube (tip and embedded base capped) + root block.

    Parameters
    ----------
    n_span : number of sections along the span (≥ 2).
    n_chord : points per side of each section (≥ 3); a section ring has ``2·n_chord`` points.
    """
    if n_span < 2 or n_chord < 3:
        raise ValueError(f"n_span, n_chord: need ≥ 2 and ≥ 3, got {n_span}, {n_chord}")
    s = np.linspace(-spec.embed / spec.span, 1.0, n_span)
    u_upper = np.linspace(1.0, 0.0, n_chord + 1)  # TE → LE on the suction side
    u_lower = np.linspace(0.0, 1.0, n_chord + 1)[1:-1]  # LE → TE on the pressure side, ends shared
    u = np.concatenate([u_upper, u_lower])
    side = np.concatenate([np.ones_like(u_upper), -np.ones_like(u_lower)])
    rings = blade_surface(spec, side[None, :], u[None, :], s[:, None])
    # Rings must run counter-clockwise seen from +z for the faces to point outwards.
    xy = rings[0, :, :2]
    area = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
    if area < 0:
        rings = rings[:, ::-1]
    v_air, f_air = _capped_tube(rings)
    half = np.array([spec.root_length / 2, spec.root_width / 2, 0.0])
    v_box, f_box = _box(-half, half + np.array([0.0, 0.0, spec.root_height]))
    mesh = Mesh(np.concatenate([v_box, v_air]), np.concatenate([f_box, f_air + len(v_box)]))
    return Blade(spec=spec, mesh=mesh)


#: A last-stage steam-turbine (nuclear) blade like the seed's Fig. 1(b): 900 mm overall.
NUCLEAR_SPEC = BladeSpec(
    name="nuclear-900",
    span=780.0,
    root_chord=240.0,
    tip_chord=150.0,
    root_thickness=0.14,
    tip_thickness=0.05,
    root_camber=0.08,
    tip_camber=0.03,
    twist=np.deg2rad(55.0),
    root_length=300.0,
    root_width=120.0,
    root_height=120.0,
)

#: An aero-engine compressor blade like the seed's Fig. 1(a): 320 mm overall.
AVIATION_SPEC = BladeSpec(
    name="aviation-320",
    span=270.0,
    root_chord=80.0,
    tip_chord=60.0,
    root_thickness=0.10,
    tip_thickness=0.05,
    root_camber=0.06,
    tip_camber=0.04,
    twist=np.deg2rad(30.0),
    root_length=100.0,
    root_width=45.0,
    root_height=50.0,
)


def nuclear_blade(*, n_span: int = 160, n_chord: int = 80) -> Blade:
    """The 900 mm nuclear blade (:data:`NUCLEAR_SPEC`) meshed with ``n_span × 2·n_chord`` airfoil points."""
    return make_blade(NUCLEAR_SPEC, n_span=n_span, n_chord=n_chord)


def aviation_blade(*, n_span: int = 80, n_chord: int = 60) -> Blade:
    """The 320 mm aviation blade (:data:`AVIATION_SPEC`) meshed with ``n_span × 2·n_chord`` airfoil points."""
    return make_blade(AVIATION_SPEC, n_span=n_span, n_chord=n_chord)
