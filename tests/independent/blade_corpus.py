"""An independent maker of blade scans for the registration corpus: none of grindcell's geometry.

Blades are lofted here from textbook sections — NACA 4-digit (Abbott & von Doenhoff §6.4) and
5-digit (230-series mean line), a compressor profile (circular-arc mean line, 25–40° turning) and a
turbine profile (circular-arc mean line, 60–75° turning, thick) — tapered and twisted along the
span, with or without a root block and a tip cap, as outward-wound triangle meshes. Fixtures of
several shapes (base plate and jaw, round chuck, V-block) are clutter fixed in the flange frame; the
blade is clamped 10–20° and 15–30 mm off nominal. Views are ray cast with Open3D directly from
viewpoints around the part, noise along the ray, strays in the scan's box. Only
``libcal.blade.Mesh`` (the data container the registration takes) is borrowed from grindcell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from libcal.blade import Mesh


@dataclass(frozen=True)
class BladeCase:
    """One blade of the corpus: section family, size, twist and ends."""

    name: str
    family: str  # "naca4", "naca5", "compressor", "turbine"
    span: float  # mm
    chord_root: float  # mm
    chord_tip: float  # mm
    twist_deg: float
    thickness: float  # of the chord
    camber: float  # naca4: max camber of the chord; compressor/turbine: turning angle, degrees
    root_block: bool
    tip_cap: bool


@dataclass(frozen=True)
class ScanCase:
    """How a blade is scanned: views, points, noise, clutter, strays."""

    n_points: int = 60_000
    views: tuple[int, ...] = (0, 1, 2, 3)  # of the 4 viewpoints around the part
    sigma: float = 0.02  # mm along the ray
    clutter: float = 0.18  # fraction of the points on the fixture (at most)
    fixture: str = "plate_jaw"  # "plate_jaw", "chuck", "vblock", "none"
    strays: float = 0.001


BLADES = (
    BladeCase("naca2412-250", "naca4", 250.0, 60.0, 35.0, 30.0, 0.12, 0.02, True, True),
    BladeCase("naca0010-150", "naca4", 150.0, 40.0, 28.0, 15.0, 0.10, 0.0, False, True),
    BladeCase("naca23015-400", "naca5", 400.0, 90.0, 60.0, 20.0, 0.15, 0.0, True, False),
    BladeCase("compressor-600", "compressor", 600.0, 110.0, 70.0, 40.0, 0.06, 35.0, True, True),
    BladeCase("turbine-300", "turbine", 300.0, 70.0, 60.0, 12.0, 0.18, 70.0, True, True),
    BladeCase("compressor-1000", "compressor", 1000.0, 180.0, 90.0, 55.0, 0.05, 25.0, True, True),
)


def _thickness(x: np.ndarray, t: float) -> np.ndarray:
    """NACA 4-digit half thickness at chord fraction ``x`` (finite trailing edge)."""
    return 5 * t * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1015 * x**4)


def _mean_line(case: BladeCase, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean line height and slope at ``x`` (chord fractions)."""
    if case.family == "naca4":
        m, p = case.camber, 0.4
        if m == 0:
            return np.zeros_like(x), np.zeros_like(x)
        fore = x < p
        y = np.where(fore, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2))
        dy = np.where(fore, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
        return y, dy
    if case.family == "naca5":  # 230 mean line: r = 0.2025, k1 = 15.957
        r, k1 = 0.2025, 15.957
        fore = x < r
        y = np.where(fore, k1 / 6 * (x**3 - 3 * r * x**2 + r**2 * (3 - r) * x), k1 * r**3 / 6 * (1 - x))
        dy = np.where(fore, k1 / 6 * (3 * x**2 - 6 * r * x + r**2 * (3 - r)), -k1 * r**3 / 6)
        return y, dy
    # circular arc through (0, 0) and (1, 0) turning the flow by ``camber`` degrees
    half = np.deg2rad(case.camber) / 2
    R = 0.5 / np.sin(half)
    yc = -R * np.cos(half)
    y = yc + np.sqrt(R**2 - (x - 0.5) ** 2)
    dy = -(x - 0.5) / np.sqrt(R**2 - (x - 0.5) ** 2)
    return y, dy


def section(case: BladeCase, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Upper and lower surfaces (n, 2) in chord units, leading edge first, sharing x."""
    beta = np.linspace(0.0, np.pi, n)
    x = 0.5 * (1 - np.cos(beta))
    yc, dy = _mean_line(case, x)
    yt = _thickness(x, case.thickness)
    th = np.arctan(dy)
    upper = np.column_stack([x - yt * np.sin(th), yc + yt * np.cos(th)])
    lower = np.column_stack([x + yt * np.sin(th), yc - yt * np.cos(th)])
    return upper, lower


def _box(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box, outward-wound: vertices (8, 3), faces (12, 3)."""
    v = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    f = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return v, np.array(f)


def _cylinder(radius: float, z0: float, z1: float, n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder about z, outward-wound."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    v = np.vstack([np.column_stack([ring, np.full(n, z0)]), np.column_stack([ring, np.full(n, z1)]),
                   [[0, 0, z0], [0, 0, z1]]])  # fmt: skip
    f = []
    for i in range(n):
        j = (i + 1) % n
        f += [(i, j, n + j), (i, n + j, n + i), (2 * n, j, i), (2 * n + 1, n + i, n + j)]
    return v, np.array(f)


def _merge(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    vs, fs, off = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return np.vstack(vs), np.vstack(fs)


def blade_mesh(case: BladeCase, n_chord: int = 40, n_span: int = 40) -> Mesh:
    """The blade lofted in {W}: span along +z from z = 0 (the root block below it, when it has one)."""
    upper, lower = section(case, n_chord)
    loop2 = np.vstack([upper, lower[:0:-1]])  # LE, upper to TE, lower back; LE once
    L = len(loop2)
    z = np.linspace(0.0, case.span, n_span)
    rings = []
    for zk in z:
        f = zk / case.span
        c = case.chord_root + f * (case.chord_tip - case.chord_root)
        th = np.deg2rad(case.twist_deg) * f
        p = (loop2 - [0.4, 0.0]) * c
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        rings.append(np.column_stack([p @ R.T, np.full(L, zk)]))
    v = np.vstack(rings)
    faces = []
    for k in range(n_span - 1):
        for i in range(L):
            a, b = k * L + i, k * L + (i + 1) % L
            faces += [(a, b, b + L), (a, b + L, a + L)]
    # the side's winding: its first face's normal points away from the section's centre
    n0 = np.cross(v[faces[0][1]] - v[faces[0][0]], v[faces[0][2]] - v[faces[0][0]])
    if np.dot(n0[:2], v[faces[0][0], :2] - v[:L, :2].mean(axis=0)) < 0:
        faces = [(a, c, b) for a, b, c in faces]

    def cap(k: int, outward_z: float) -> list[tuple[int, int, int]]:
        """Strips between upper[i] (index i) and lower[i] (index L - i); the LE a triangle."""
        o = k * L
        out = [(o, o + 1, o + L - 1)]
        for i in range(1, n_chord - 1):
            u0, u1, l0, l1 = o + i, o + i + 1, o + L - i, o + L - i - 1
            out += [(u0, u1, l1), (u0, l1, l0)]
        a, b, c = out[0]
        if np.cross(v[b] - v[a], v[c] - v[a])[2] * outward_z < 0:
            out = [(a, c, b) for a, b, c in out]
        return out

    faces += cap(0, -1.0)
    if case.tip_cap:
        faces += cap(n_span - 1, 1.0)
    f = np.array(faces)
    parts = [(v, f)]
    if case.root_block:
        lo2, hi2 = v[:L, :2].min(axis=0), v[:L, :2].max(axis=0)
        m = 0.15 * case.chord_root
        h = 0.4 * case.chord_root
        parts.append(
            _box(np.array([lo2[0] - m, lo2[1] - 2 * m, -h]), np.array([hi2[0] + m, hi2[1] + 2 * m, 0.0]))
        )
    V, F = _merge(parts)
    return Mesh(V, F)


def fixture_mesh(kind: str, case: BladeCase, standoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Clutter fixed on the flange ({E}, mm) near the blade's nominal root at ``standoff`` along z_E."""
    c = case.chord_root
    if kind == "plate_jaw":
        plate = _box(
            np.array([-1.2 * c, -0.9 * c, 0.2 * standoff]), np.array([1.2 * c, 0.9 * c, 0.45 * standoff])
        )
        jaw = _box(
            np.array([-0.9 * c, 0.5 * c, 0.45 * standoff]), np.array([0.9 * c, 0.8 * c, standoff + 0.2 * c])
        )
        return _merge([plate, jaw])
    if kind == "chuck":
        return _cylinder(0.9 * c, 0.1 * standoff, 0.8 * standoff)
    if kind == "vblock":
        left = _box(
            np.array([-c, -0.8 * c, 0.3 * standoff]), np.array([-0.55 * c, 0.8 * c, standoff + 0.3 * c])
        )
        right = _box(
            np.array([0.55 * c, -0.8 * c, 0.3 * standoff]), np.array([c, 0.8 * c, standoff + 0.3 * c])
        )
        base = _box(np.array([-c, -0.8 * c, 0.0]), np.array([c, 0.8 * c, 0.3 * standoff]))
        return _merge([left, right, base])
    raise ValueError(f"fixture: unknown kind {kind!r}")


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def nominal(standoff: float, root_block: bool, case: BladeCase) -> np.ndarray:
    """Nominal T_E_W: blade z along z_E, its lowest face ``standoff`` mm out."""
    T = np.eye(4)
    T[2, 3] = standoff + (0.4 * case.chord_root if root_block else 0.0)
    return T


def true_clamping(T_nominal: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Nominal moved by 10–20° about a random axis and 15–30 mm in a random direction (in {E})."""
    R = _rotation(rng.normal(size=3), np.deg2rad(rng.uniform(10.0, 20.0)))
    d = rng.normal(size=3)
    t = d / np.linalg.norm(d) * rng.uniform(15.0, 30.0)
    E = np.eye(4)
    E[:3, :3], E[:3, 3] = R, t
    centre = T_nominal[:3, 3].copy()  # rotate about the nominal root, as a crooked clamp does
    C, Ci = np.eye(4), np.eye(4)
    C[:3, 3], Ci[:3, 3] = centre, -centre
    return C @ E @ Ci @ T_nominal


def _views(centre: np.ndarray, distance: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Four viewpoints (origin, look-at) around z_E, pitched ±30°."""
    out = []
    for k, az in enumerate(np.deg2rad([0.0, 90.0, 180.0, 270.0])):
        el = np.deg2rad(30.0 if k % 2 == 0 else -30.0)
        d = np.array([np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)])
        out.append((centre + distance * d, centre))
    return out


def _cast(
    scene: object,
    blade_id: int,
    sc: ScanCase,
    centre: np.ndarray,
    radius: float,
    n: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (M, 3), view (M,) and clutter flag (M,) of ``n``×``n`` rays per view."""
    distance = 2.5 * radius
    pts, vidx, clut = [], [], []
    for k in sc.views:
        o, at = _views(centre, distance)[k]
        fwd = (at - o) / np.linalg.norm(at - o)
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        half = np.arctan(1.1 * radius / distance)
        u, w = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
        d = fwd + np.tan(half) * (u.reshape(-1, 1) * right + w.reshape(-1, 1) * up)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        rays = np.hstack([np.broadcast_to(o, d.shape), d]).astype(np.float32)
        ans = scene.cast_rays(o3d.core.Tensor(rays))
        t = ans["t_hit"].numpy().astype(np.float64)
        nrm = ans["primitive_normals"].numpy().astype(np.float64)
        gid = ans["geometry_ids"].numpy()
        hit = np.isfinite(t)
        cos = np.abs(np.sum(nrm * d, axis=1))
        ok = hit & (cos > np.cos(np.deg2rad(75.0)))
        tt = t[ok] + rng.normal(0.0, sc.sigma, ok.sum())
        pts.append(o + tt[:, None] * d[ok])
        vidx.append(np.full(ok.sum(), k))
        clut.append(gid[ok] != blade_id)
    return np.vstack(pts), np.concatenate(vidx), np.concatenate(clut)


@dataclass(frozen=True)
class Scan:
    """A merged scan in {E}: points, their view, which are clutter or strays, and the truth."""

    points_E: np.ndarray
    view: np.ndarray
    clutter: np.ndarray  # bool: on the fixture or a stray
    T_E_W: np.ndarray
    T_E_W_nominal: np.ndarray


def scan(
    mesh: Mesh, case: BladeCase, sc: ScanCase, rng: np.random.Generator, *, T_E_W: np.ndarray | None = None
) -> Scan:
    """Ray cast ``mesh`` clamped off nominal (or at ``T_E_W``) among the fixture from ``sc.views``."""
    standoff = 60.0
    T0 = nominal(standoff, case.root_block, case)
    T = true_clamping(T0, rng) if T_E_W is None else T_E_W
    scene = o3d.t.geometry.RaycastingScene()
    vb = mesh.vertices @ T[:3, :3].T + T[:3, 3]
    blade_id = scene.add_triangles(vb.astype(np.float32), np.asarray(mesh.faces, dtype=np.uint32))
    if sc.fixture != "none":
        fv, ff = fixture_mesh(sc.fixture, case, standoff)
        scene.add_triangles(fv.astype(np.float32), ff.astype(np.uint32))
    lo, hi = vb.min(axis=0), vb.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    n = int(np.sqrt(sc.n_points / len(sc.views) / 0.25)) + 30
    P, V, C = _cast(scene, blade_id, sc, centre, radius, n, rng)
    if (~C).sum() < sc.n_points:  # the part fills less of the field than guessed: finer rays
        n = int(n * np.sqrt(1.1 * sc.n_points / max((~C).sum(), 1))) + 1
        P, V, C = _cast(scene, blade_id, sc, centre, radius, n, rng)
    # clutter at most the asked fraction, then thin to the asked count
    blade_idx, fix_idx = np.flatnonzero(~C), np.flatnonzero(C)
    n_fix = min(len(fix_idx), int(sc.clutter / (1 - sc.clutter) * len(blade_idx)))
    keep = np.concatenate([blade_idx, rng.choice(fix_idx, n_fix, replace=False)])
    if len(keep) > sc.n_points:
        keep = rng.choice(keep, sc.n_points, replace=False)
    P, V, C = P[keep], V[keep], C[keep]
    n_stray = int(sc.strays * len(P))
    slo, shi = P.min(axis=0), P.max(axis=0)
    strays = rng.uniform(slo, shi, (n_stray, 3))
    P = np.vstack([P, strays])
    V = np.concatenate([V, rng.choice(np.asarray(sc.views), n_stray)])
    C = np.concatenate([C, np.ones(n_stray, dtype=bool)])
    order = rng.permutation(len(P))
    return Scan(P[order], V[order], C[order], T, T0)


def surface_points(mesh: Mesh, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points uniformly over the mesh's area (for the RMS over the part), mm in {W}."""
    v, f = mesh.vertices, mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    i = rng.choice(len(f), n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    return (1 - s)[:, None] * a[i] + (s * (1 - r2))[:, None] * b[i] + (s * r2)[:, None] * c[i]


def rms_over_part(surface_W: np.ndarray, T_a: np.ndarray, T_b: np.ndarray) -> float:
    """RMS distance (mm) between the part's surface placed by two T_E_W."""
    d = surface_W @ (T_a[:3, :3] - T_b[:3, :3]).T + (T_a[:3, 3] - T_b[:3, 3])
    return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))
