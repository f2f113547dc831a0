"""Shared simulation for the sphere-fitting tests: noisy points uniform by area over a cap."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

CapCloud = Callable[..., np.ndarray]


def _cap_cloud(
    n: int,
    half_angle: float,
    sigma: float,
    rng: np.random.Generator,
    *,
    centre: tuple[float, float, float] = (3.0, -2.0, 250.0),
    radius: float = 30.0,
    outliers: float = 0.0,
) -> np.ndarray:
    """(n, 3) mm on the cap facing −z (towards a scanner at the origin), noise σ along the normal;
    a fraction ``outliers`` of them displaced uniformly by up to ±5 mm per axis."""
    cos_t = rng.uniform(np.cos(half_angle), 1.0, n)
    sin_t = np.sqrt(1.0 - cos_t**2)
    psi = rng.uniform(0.0, 2.0 * np.pi, n)
    u = np.column_stack([sin_t * np.cos(psi), sin_t * np.sin(psi), -cos_t])
    p = np.asarray(centre) + (radius + rng.normal(0.0, sigma, n))[:, None] * u
    k = round(outliers * n)
    if k:
        idx = rng.choice(n, k, replace=False)
        p[idx] += rng.uniform(-5.0, 5.0, (k, 3))
    return p


@pytest.fixture
def cap_cloud() -> CapCloud:
    """The cap simulator (centre default (3, −2, 250) mm, axis −z, radius 30 mm)."""
    return _cap_cloud
