"""The sphere fit weighted by the scanner's noise model, and the full-cloud stage of large clouds.

The clouds here come from this file's own sampler: exact points on a cap seen from a scanner at
the origin of {S}, then noise drawn in each point's ray frame (σ along the ray, σ across it) —
nothing of it is shared with libcal's noise model or its fitter.
"""

from __future__ import annotations

import numpy as np
import pytest

from libcal.fitting import ScannerNoise, centre_covariance_bound, fit_sphere, refine_sphere

CENTRE = np.array([3.0, -2.0, 250.0])
RADIUS = 30.0
S_RAY, S_LAT = 0.03, 0.01


def ray_noise_cap(
    n: int,
    half_angle_deg: float,
    rng: np.random.Generator,
    *,
    radius: float = RADIUS,
    s_ray: float = S_RAY,
    s_lat: float = S_LAT,
    outliers: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact points (n, 3) uniform by area over the cap facing the origin, and measured ones.

    Noise: σ ``s_ray`` along the ray from the origin, ``s_lat`` on each axis across it; a
    fraction ``outliers`` moved by up to ±5 mm per axis.
    """
    axis = -CENTRE / np.linalg.norm(CENTRE)
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    cos_t = rng.uniform(np.cos(np.deg2rad(half_angle_deg)), 1.0, n)
    sin_t = np.sqrt(1.0 - cos_t**2)
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    u = cos_t[:, None] * axis + (sin_t * np.cos(psi))[:, None] * e1 + (sin_t * np.sin(psi))[:, None] * e2
    exact = CENTRE + radius * u
    ray = exact / np.linalg.norm(exact, axis=1)[:, None]
    across = np.cross(ray, [0.0, 1.0, 0.0])
    across /= np.linalg.norm(across, axis=1)[:, None]
    other = np.cross(ray, across)
    noise = rng.normal(size=(n, 3)) * [s_ray, s_lat, s_lat]
    measured = exact + noise[:, :1] * ray + noise[:, 1:2] * across + noise[:, 2:] * other
    k = round(outliers * n)
    if k:
        idx = rng.choice(n, k, replace=False)
        measured[idx] += rng.uniform(-5.0, 5.0, (k, 3))
    return exact, measured


def own_bound(exact: np.ndarray) -> float:
    """√trace of the CRB written out here: information Σ u uᵀ / (σ_ray² cos² + σ_lat² sin²)."""
    u = (exact - CENTRE) / RADIUS
    ray = exact / np.linalg.norm(exact, axis=1)[:, None]
    cos2 = np.einsum("ij,ij->i", u, ray) ** 2
    var = S_RAY**2 * cos2 + S_LAT**2 * (1.0 - cos2)
    info = (u / var[:, None]).T @ u
    return float(np.sqrt(np.trace(np.linalg.inv(info))))


NOISE = ScannerNoise(sigma_ray=S_RAY, sigma_lateral=S_LAT)


def test_the_library_bound_is_the_one_written_out_here() -> None:
    exact, _ = ray_noise_cap(3000, 80.0, np.random.default_rng(0))
    cov = centre_covariance_bound(exact, CENTRE, NOISE.residual_variance(exact, CENTRE))
    assert np.sqrt(np.trace(cov)) == pytest.approx(own_bound(exact), rel=1e-9)


def test_weighted_fit_reaches_the_bound_where_the_unweighted_does_not() -> None:
    """Simulate → perturb → recover over 60 seeds on a 90° cap (rim normals across the rays):
    the weighted fit's RMS centre error within 1.1× the bound (Monte Carlo spread ±9 %), the
    unweighted one's more than 1.08× the weighted one's on the same clouds."""
    sq_w, sq_u, bounds = [], [], []
    for seed in range(60):
        exact, p = ray_noise_cap(4000, 90.0, np.random.default_rng(seed))
        weighted = fit_sphere(p, np.random.default_rng(seed), noise=NOISE)
        plain = fit_sphere(p, np.random.default_rng(seed))
        assert weighted.accepted and weighted.converged, weighted.reason or weighted.message
        assert "weighted by the noise model" in weighted.message
        sq_w.append(np.sum((weighted.centre - CENTRE) ** 2))
        sq_u.append(np.sum((plain.centre - CENTRE) ** 2))
        bounds.append(own_bound(exact) ** 2)
    bound = np.sqrt(np.mean(bounds))
    rms_w, rms_u = np.sqrt(np.mean(sq_w)), np.sqrt(np.mean(sq_u))
    assert rms_w <= 1.1 * bound
    assert rms_u >= 1.08 * rms_w


def test_weighted_fit_recovers_an_exact_sphere_exactly() -> None:
    exact, _ = ray_noise_cap(5000, 60.0, np.random.default_rng(1))
    fit = fit_sphere(exact, np.random.default_rng(1), noise=NOISE)
    np.testing.assert_allclose(fit.centre, CENTRE, atol=1e-9)
    assert fit.free_radius == pytest.approx(RADIUS, abs=1e-9)


def test_weighted_covariance_matches_the_scatter() -> None:
    """The reported centre σ agree with the bound (the weights are the true inverse variances)."""
    exact, p = ray_noise_cap(20_000, 75.0, np.random.default_rng(2))
    fit = fit_sphere(p, np.random.default_rng(2), noise=NOISE)
    assert np.sqrt(np.trace(fit.centre_cov)) == pytest.approx(own_bound(exact), rel=0.05)


def test_weighted_fit_with_outliers_keeps_them_out() -> None:
    exact, p = ray_noise_cap(20_000, 75.0, np.random.default_rng(3), outliers=0.05)
    fit = fit_sphere(p, np.random.default_rng(3), noise=NOISE)
    off = np.abs(np.linalg.norm(p - CENTRE, axis=1) - RADIUS) > 0.5
    assert fit.accepted
    assert not np.any(fit.inliers & off)
    assert np.linalg.norm(fit.centre - CENTRE) <= 5.0 * own_bound(exact[~off])


def test_weighted_fit_flags_a_sphere_of_the_wrong_diameter() -> None:
    _, p = ray_noise_cap(20_000, 75.0, np.random.default_rng(4), radius=29.5)
    fit = fit_sphere(p, np.random.default_rng(4), noise=NOISE)
    assert not fit.accepted
    assert "diameter off nominal by -1.0" in fit.reason


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sigma_ray": (-0.01, 0.02)}, "sigma_ray: expected two finite mm values >= 0"),
        ({"sigma_lateral": np.nan}, "sigma_lateral: expected two finite mm values"),
        ({"depth": (300.0, 200.0)}, "depth: expected near < far"),
        ({"axis": (0.0, 0.0, 0.0)}, "axis: expected a non-zero view direction"),
        ({"origin": (0.0, 1.0)}, "origin"),
        ({"sigma_ray": 0.0, "sigma_lateral": 0.0}, "all zero leave nothing to weight by"),
    ],
)
def test_bad_noise_models_are_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ScannerNoise(**kwargs)  # type: ignore[arg-type]


def test_range_dependent_sigma_is_linear_in_depth_and_clamped() -> None:
    noise = ScannerNoise(sigma_ray=(0.01, 0.03), sigma_lateral=0.0, depth=(100.0, 300.0))
    # Points straight down the view axis on a sphere centred further out: normal along the ray.
    centre = np.array([0.0, 0.0, 500.0])
    points = np.array([[0.0, 0.0, z] for z in (50.0, 100.0, 200.0, 300.0, 400.0)])
    np.testing.assert_allclose(noise.residual_variance(points, centre), [1e-4, 1e-4, 4e-4, 9e-4, 9e-4])


@pytest.mark.parametrize("outliers", [0.0, 0.02])
def test_large_cloud_fit_is_the_least_squares_optimum_of_its_inliers(outliers: float) -> None:
    """Above the sample size the fit is carried to every point: its centre is the geometric
    least-squares optimum over its own inliers (checked by the plain LM of refine_sphere)."""
    _, p = ray_noise_cap(150_000, 60.0, np.random.default_rng(5), outliers=outliers)
    fit = fit_sphere(p, np.random.default_rng(5))
    assert fit.converged and "full-cloud passes" in fit.message
    check = refine_sphere(p[fit.inliers], CENTRE, RADIUS, tolerance=1e-10)
    np.testing.assert_allclose(fit.centre, check.centre, atol=1e-8)
    free = refine_sphere(p[fit.inliers], CENTRE, RADIUS, fix_radius=False, tolerance=1e-10)
    assert fit.free_radius == pytest.approx(free.radius, abs=1e-5)
    scale = float(np.max(np.diag(check.centre_cov)))
    np.testing.assert_allclose(fit.centre_cov, check.centre_cov, rtol=1e-3, atol=1e-3 * scale)
