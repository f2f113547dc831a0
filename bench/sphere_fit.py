"""Sphere-fit benchmark (issue 3): centre error against the Cramér–Rao bound, and speed, beside peers.

Run: ``python bench/sphere_fit.py [--seeds 20]``. For 20k points uniform over caps of 30°, 45° and
60° (R = 30 mm, σ = 0.02 mm along the normal, 2 % outliers displaced by up to ±5 mm), every
estimator sees the same clouds in this run:

- ours: ``libcal.fitting.fit_sphere`` (RANSAC with a 3-point fixed-radius sample, MAD-trimmed
  geometric LM refit), radius fixed at 30 mm, and the same with the radius free;
- plain Kåsa: the linear algebraic fit on all points (what many scripts do);
- pyransac3d ``Sphere.fit`` (the real package, if installed; thresh 0.2 mm, 1000 iterations, its
  defaults), which keeps its best 4-point sample and never refits;
- a vectorised emulation of that same algorithm (best 4-point sample by inlier count, no refit),
  labelled as an emulation;
- Open3D: it has no sphere fitter (only planes, via ``segment_plane``), so it has no entry.

The error is the RMS over seeds of the centre error's length, against the CRB of the same
quantity (``√(2σ_lat² + σ_ax²)``, radius fixed or free, for the 98 % inliers); over 20 seeds an
RMS has a statistical spread of about ±16 %, and the caps share their seeds. Then the
throughput on a 1M-point 60° cap with 2 % outliers: ``fit_sphere`` end to end (RANSAC, trim,
size check, verdict; unweighted and weighted), its sample stage alone (the same call on the
10k-point strided sample it starts from), the fixed-radius geometric fit ``refine_sphere``,
plain least squares (Kåsa, ``numpy.linalg.lstsq`` on all points) as the peer and the floor of one
NumPy pass over the points (``einsum`` row norms), all from the same run (best of 5; issue 20).

Issue 20's anisotropic rows: the scanner at the origin of {S}, noise 0.03 mm along each point's
view ray and 0.01 mm across it (3×), 20k points on caps of 60°, 75° and 90° facing the scanner
(drawn by this file's own sampler), 2 % outliers; the weighted fit (``noise=ScannerNoise``)
and the unweighted one beside the Cramér–Rao bound of the same points
(``centre_covariance_bound``) and the best an unweighted least-squares fit can do (its sandwich
covariance). Timings are medians on whatever else the machine is running.
"""

from __future__ import annotations

import argparse
import random
import time
from collections.abc import Callable
from importlib import metadata

import numpy as np

from libcal.fitting import ScannerNoise, centre_covariance_bound, centre_crb, fit_sphere, refine_sphere

N_POINTS = 20_000
SIGMA = 0.02
OUTLIERS = 0.02
RADIUS = 30.0
CENTRE = np.array([3.0, -2.0, 250.0])
CAPS_DEG = (30, 45, 60)

Fitter = Callable[[np.ndarray, int], np.ndarray]


def cap_cloud(n: int, half_angle: float, rng: np.random.Generator, outliers: float) -> np.ndarray:
    """(n, 3) mm uniform by area over the cap facing −z, σ along the normal, some outliers."""
    cos_t = rng.uniform(np.cos(half_angle), 1.0, n)
    sin_t = np.sqrt(1.0 - cos_t**2)
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    u = np.column_stack([sin_t * np.cos(psi), sin_t * np.sin(psi), -cos_t])
    p = CENTRE + (RADIUS + rng.normal(0.0, SIGMA, n))[:, None] * u
    k = round(outliers * n)
    idx = rng.choice(n, k, replace=False)
    p[idx] += rng.uniform(-5.0, 5.0, (k, 3))
    return p


def ours_fixed(p: np.ndarray, seed: int) -> np.ndarray:
    return fit_sphere(p, np.random.default_rng(seed)).centre


def ours_free(p: np.ndarray, seed: int) -> np.ndarray:
    return fit_sphere(p, np.random.default_rng(seed), fix_radius=False).centre


def kasa(p: np.ndarray, seed: int) -> np.ndarray:
    A = np.column_stack([2.0 * p, np.ones(len(p))])
    return np.linalg.lstsq(A, np.einsum("ij,ij->i", p, p), rcond=None)[0][:3]


def best_four_point_sample(p: np.ndarray, seed: int) -> np.ndarray:
    """Peer emulation of pyransac3d's sphere RANSAC: 1000 4-point samples, keep the one with the
    most points within 0.2 mm of its surface, no refit. Vectorised, so faster than the original."""
    rng = np.random.default_rng(seed)
    best, best_count = np.zeros(3), -1
    for _ in range(1000 // 25):
        s = p[rng.integers(0, len(p), size=(25, 4))]
        D = s[:, 1:] - s[:, :1]
        rhs = 0.5 * np.einsum("kij,kij->ki", D, D)
        ok = np.abs(np.linalg.det(D)) > 1e-12
        off = np.linalg.solve(D[ok], rhs[ok][..., None])[..., 0]
        centres, radii = s[ok, 0] + off, np.linalg.norm(off, axis=1)
        diff = p[None, :, :] - centres[:, None, :]
        dist = np.sqrt(np.einsum("hij,hij->hi", diff, diff))
        counts = np.count_nonzero(np.abs(dist - radii[:, None]) <= 0.2, axis=1)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best, best_count = centres[k], int(counts[k])
    return best


def pyransac3d_fit() -> Fitter | None:
    try:
        import pyransac3d
    except ImportError:
        return None

    def fit(p: np.ndarray, seed: int) -> np.ndarray:
        random.seed(seed)
        centre, _, _ = pyransac3d.Sphere().fit(p, thresh=0.2, maxIteration=1000)
        return np.asarray(centre, dtype=np.float64)

    return fit


def run(fitter: Fitter, clouds: list[np.ndarray]) -> tuple[float, float, float]:
    """RMS centre error (µm), mean error length (µm), median time per fit (ms)."""
    errors, times = [], []
    for seed, p in enumerate(clouds):
        t0 = time.perf_counter()
        c = fitter(p, 1000 + seed)
        times.append(time.perf_counter() - t0)
        errors.append(np.linalg.norm(c - CENTRE))
    e = np.asarray(errors) * 1e3
    return float(np.sqrt(np.mean(e**2))), float(np.mean(e)), float(np.median(times) * 1e3)


def _best(call: Callable[[], object], repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    return best


def throughput(n: int = 1_000_000, repeats: int = 5) -> None:
    """End-to-end and per-stage speed on ``n`` points of a 60° cap with 2 % outliers, beside the
    peer and the floor, from one run (best of ``repeats``)."""
    p = cap_cloud(n, np.deg2rad(60), np.random.default_rng(0), OUTLIERS)
    clean = cap_cloud(n, np.deg2rad(60), np.random.default_rng(0), 0.0)
    start = CENTRE + np.array([0.05, -0.05, 0.1])
    noise = ScannerNoise()
    rows = [
        ("fit_sphere end to end (robust stage included)", lambda: fit_sphere(p, np.random.default_rng(1)), n),
        (
            "fit_sphere weighted by ScannerNoise, end to end",
            lambda: fit_sphere(p, np.random.default_rng(1), noise=noise),
            n,
        ),
        (
            "  its sample stage alone (RANSAC + trim, 10k strided)",
            lambda: fit_sphere(p[:: n // 10_000], np.random.default_rng(1)),
            n,
        ),
        ("refine_sphere, fixed radius, clean points", lambda: refine_sphere(clean, start, RADIUS), n),
        ("plain least squares (Kåsa lstsq, peer)", lambda: kasa(p, 0), n),
        ("floor: one NumPy pass (einsum row norms)", lambda: np.einsum("ij,ij->i", p, p), n),
    ]
    print(
        f"\nThroughput, {n // 1_000_000}M points, 60° cap, {OUTLIERS:.0%} outliers (best of {repeats}; goal: "
        "fit_sphere end to end ≥ 10 M points/s)"
    )
    fit = fit_sphere(p, np.random.default_rng(1))
    for name, call, m in rows:
        t = _best(call, repeats)
        print(f"  {name:55s} {t * 1e3:8.1f} ms {m / t / 1e6:7.1f} M points/s")
    print(f"  ({fit.message})")


def _ray_noise_cap(
    n: int, half_angle: float, rng: np.random.Generator, s_ray: float, s_lat: float, outliers: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact and measured points (n, 3): the cap facing the scanner at the origin, σ ``s_ray``
    along each point's view ray and ``s_lat`` on each axis across it, some outliers."""
    axis = -CENTRE / np.linalg.norm(CENTRE)
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    cos_t = rng.uniform(np.cos(half_angle), 1.0, n)
    sin_t = np.sqrt(1.0 - cos_t**2)
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    u = cos_t[:, None] * axis + (sin_t * np.cos(psi))[:, None] * e1 + (sin_t * np.sin(psi))[:, None] * e2
    exact = CENTRE + RADIUS * u
    ray = exact / np.linalg.norm(exact, axis=1)[:, None]
    a = np.cross(ray, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a, axis=1)[:, None]
    b = np.cross(ray, a)
    e = rng.normal(size=(n, 3)) * [s_ray, s_lat, s_lat]
    p = exact + e[:, :1] * ray + e[:, 1:2] * a + e[:, 2:] * b
    k = round(outliers * n)
    idx = rng.choice(n, k, replace=False)
    p[idx] += rng.uniform(-5.0, 5.0, (k, 3))
    return exact, p


def anisotropic(seeds: int) -> None:
    """Issue 20: weighted and unweighted fits beside the bound, noise along the ray 3× lateral."""
    s_ray, s_lat = 0.03, 0.01
    noise = ScannerNoise(sigma_ray=s_ray, sigma_lateral=s_lat)
    print(
        f"\nAnisotropic noise: σ {s_ray} mm along the view ray, {s_lat} mm across (3×), scanner at the "
        f"origin, {N_POINTS} points, {OUTLIERS:.0%} outliers, {seeds} seeds "
        "(goal: weighted ≤ 1.05× the bound)"
    )
    print(
        f"  {'cap':>5s} {'CRB µm':>8s} {'weighted ×CRB':>14s} {'unweighted ×CRB':>16s} "
        f"{'best unweighted ×CRB':>21s}"
    )
    for cap in (60, 75, 90):
        phi = np.deg2rad(cap)
        sq_w, sq_u, crb, sandwich = [], [], [], []
        for s in range(seeds):
            exact, p = _ray_noise_cap(
                N_POINTS, phi, np.random.default_rng(30_000 + s), s_ray, s_lat, OUTLIERS
            )
            good = exact[np.abs(np.linalg.norm(p - CENTRE, axis=1) - RADIUS) < 0.5]
            var = noise.residual_variance(good, CENTRE)
            crb.append(np.trace(centre_covariance_bound(good, CENTRE, var)))
            u = (good - CENTRE) / RADIUS
            A_inv = np.linalg.inv(u.T @ u)
            sandwich.append(np.trace(A_inv @ ((u * var[:, None]).T @ u) @ A_inv))
            sq_w.append(np.sum((fit_sphere(p, np.random.default_rng(s), noise=noise).centre - CENTRE) ** 2))
            sq_u.append(np.sum((fit_sphere(p, np.random.default_rng(s)).centre - CENTRE) ** 2))
        bound = np.sqrt(np.mean(crb))
        print(
            f"  {cap:4d}° {bound * 1e3:8.3f} {np.sqrt(np.mean(sq_w)) / bound:14.3f} "
            f"{np.sqrt(np.mean(sq_u)) / bound:16.3f} {np.sqrt(np.mean(sandwich)) / bound:21.3f}"
        )
    print(
        f"  (Monte Carlo spread of each ratio ≈ ±{100 / np.sqrt(2 * seeds):.0f} %; "
        "the caps share their seeds)"
    )


def bound_grid(seeds: int) -> None:
    """Ours against the CRB over caps 30–180° and N 1k–100k, clean and with 20 % clutter."""
    print("\nCentre error / CRB, radius fixed (goal ≤ 1.05 clean, ≤ 1.2 with 20 % clutter+outliers)")
    print(f"  {'cap':>5s} {'N':>7s} {'CRB µm':>8s} {'clean ×CRB':>11s} {'20 % ×CRB':>10s}")
    for cap in (30, 60, 90, 180):
        phi = np.deg2rad(cap)
        for n in (1_000, 10_000, 100_000):
            row = []
            for frac in (0.0, 0.2):
                n_in = round(n * (1 - frac))
                # Small clouds are cheap: more seeds there keep the ratio's spread near ±3 %.
                n_seeds = seeds * {1_000: 5, 10_000: 2}.get(n, 1)
                clouds = [cap_cloud(n, phi, np.random.default_rng(10_000 + s), frac) for s in range(n_seeds)]
                rms, _, _ = run(ours_fixed, clouds)
                row.append(rms / (centre_crb(n_in, phi, SIGMA).total * 1e3))
            crb = centre_crb(n, phi, SIGMA).total * 1e3
            print(f"  {cap:4d}° {n:7d} {crb:8.3f} {row[0]:11.2f} {row[1]:10.2f}")


def axial_bias(seeds: int) -> None:
    """Mean axial error on a 30° cap, 20k clean points: ours against plain Kåsa."""
    phi = np.deg2rad(30)
    clouds = [cap_cloud(N_POINTS, phi, np.random.default_rng(20_000 + s), 0.0) for s in range(seeds)]
    for name, fitter in (
        ("ours, radius fixed", ours_fixed),
        ("ours, radius free", ours_free),
        ("plain Kåsa (peer)", kasa),
    ):
        axial = [float((fitter(p, s) - CENTRE)[2]) for s, p in enumerate(clouds)]
        mean, sem = np.mean(axial) * 1e3, np.std(axial, ddof=1) / np.sqrt(len(axial)) * 1e3
        print(
            f"  axial bias, 30° cap, 20k points, {name:20s}: {mean:+.3f} ± {sem:.3f} µm "
            "(goal |bias| < 0.2 µm)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()

    real = pyransac3d_fit()
    peers: list[tuple[str, Fitter]] = [
        ("ours, radius fixed", ours_fixed),
        ("ours, radius free", ours_free),
        ("plain Kåsa (peer)", kasa),
    ]
    if real is not None:
        peers.append((f"pyransac3d {metadata.version('pyransac3d')} (real, peer)", real))
    peers.append(("best 4-pt sample, no refit (pyransac3d emulation)", best_four_point_sample))

    print(
        f"Sphere fit: N = {N_POINTS}, σ = {SIGMA} mm, {OUTLIERS:.0%} outliers, R = {RADIUS} mm, "
        f"{args.seeds} seeds; error = RMS over seeds of |c − c_true|"
    )
    if real is None:
        print("pyransac3d is not installed: only its emulation is run")
    print("Open3D: no sphere fitter (segment_plane fits planes only) — no entry")
    for cap in CAPS_DEG:
        phi = np.deg2rad(cap)
        clouds = [cap_cloud(N_POINTS, phi, np.random.default_rng(s), OUTLIERS) for s in range(args.seeds)]
        n_in = round(N_POINTS * (1 - OUTLIERS))
        fixed, free = centre_crb(n_in, phi, SIGMA), centre_crb(n_in, phi, SIGMA, fix_radius=False)
        print(
            f"\ncap half-angle {cap}°: CRB {fixed.total * 1e3:.3f} µm (radius fixed), "
            f"{free.total * 1e3:.3f} µm (radius free)"
        )
        print(f"  {'estimator':52s} {'RMS err µm':>10s} {'mean µm':>9s} {'×CRB':>7s} {'ms/fit':>8s}")
        for name, fitter in peers:
            rms, mean, ms = run(fitter, clouds)
            bound = free.total if "free" in name else fixed.total
            print(f"  {name:52s} {rms:10.3f} {mean:9.3f} {rms / (bound * 1e3):7.2f} {ms:8.2f}")
    throughput()
    anisotropic(max(args.seeds, 100))
    bound_grid(max(args.seeds, 60))
    print()
    axial_bias(max(args.seeds, 100))


if __name__ == "__main__":
    main()
