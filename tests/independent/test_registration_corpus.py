"""Registration corpus: blades of several families, sizes and ends, among fixtures of several shapes,
clamped 10–20° and 15–30 mm off nominal, scanned by an independent generator (``blade_corpus``:
no grindcell geometry) — each case accepted within its stated accuracy, the wrong part refused.

Kept small for the default suite (about 25k points a scan); ``bench/blade.py --only corpus`` runs
the whole corpus at 1M points beside Open3D's pipelines.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from blade_corpus import BLADES, BladeCase, ScanCase, blade_mesh, rms_over_part, scan, surface_points

from libcal.blade import Mesh
from libcal.registration import RegistrationModel, RegistrationSettings, prepare_model, register_points

N_POINTS = 25_000

#: Stated accuracy, RMS over the part's surface (mm), at σ = 0.02 mm along the ray and ~25k points;
#: it scales with the noise. The 1M-point bench's worst is far below.
TOLERANCE_MM = 0.005

SETTINGS = RegistrationSettings(num_threads=1)


@cache
def _blade(name: str) -> tuple[BladeCase, Mesh, RegistrationModel, np.ndarray]:
    case = next(b for b in BLADES if b.name == name)
    mesh = blade_mesh(case)
    spacing = max(0.7, float(np.linalg.norm(mesh.extent)) / 800)
    model = prepare_model(mesh, np.random.default_rng(0), spacing=spacing)
    return case, mesh, model, surface_points(mesh, 5000, np.random.default_rng(1))


#: (blade, scan, with the nominal clamping as prior, seed): every family, size and end, each
#: fixture, 30 % clutter, views missing, 10× noise.
CASES = [
    ("naca2412-250", ScanCase(N_POINTS), False, 1),
    ("naca0010-150", ScanCase(N_POINTS, fixture="chuck"), False, 2),
    ("naca23015-400", ScanCase(N_POINTS, fixture="vblock", clutter=0.30), False, 3),
    ("compressor-600", ScanCase(N_POINTS, views=(0, 1, 2)), True, 4),
    ("turbine-300", ScanCase(N_POINTS, sigma=0.2), False, 5),
    ("compressor-1000", ScanCase(N_POINTS, views=(0, 3), clutter=0.25), True, 6),
]


@pytest.mark.parametrize(("name", "sc", "use_prior", "seed"), CASES, ids=[c[0] for c in CASES])
def test_corpus_scan_is_registered(name: str, sc: ScanCase, use_prior: bool, seed: int) -> None:
    case, mesh, model, surface = _blade(name)
    s = scan(mesh, case, sc, np.random.default_rng(seed))
    assert rms_over_part(surface, s.T_E_W, s.T_E_W_nominal) > 5.0  # the clamping error is real
    prior = s.T_E_W_nominal if use_prior else None
    res = register_points(model, s.points_E, T_E_W_prior=prior, settings=SETTINGS)
    assert res.accepted, res.message
    assert rms_over_part(surface, res.T_E_W, s.T_E_W) < TOLERANCE_MM * sc.sigma / 0.02


def test_wrong_blade_is_refused() -> None:
    # The turbine blade's scan against the NACA 2412 blade's model: same cell, different part.
    case, mesh, _, _ = _blade("turbine-300")
    _, _, model, _ = _blade("naca2412-250")
    s = scan(mesh, case, ScanCase(N_POINTS), np.random.default_rng(7))
    res = register_points(model, s.points_E, settings=SETTINGS)
    assert not res.accepted
    assert "fitness" in res.message and "wrong part" in res.message


def test_a_slide_to_another_pose_is_refused_not_accepted() -> None:
    # The 1000 mm compressor blade seen from three views: no hypothesis lands on the pose, and the
    # fine stage, run to convergence, slides the best one 72 mm along the span (twist compensating)
    # to a fitness above the minimum — a pose nobody scored against the others.
    case, mesh, model, surface = _blade("compressor-1000")
    s = scan(mesh, case, ScanCase(20_000, views=(0, 1, 2)), np.random.default_rng(5030))
    res = register_points(model, s.points_E, settings=SETTINGS)
    assert rms_over_part(surface, res.T_E_W, s.T_E_W) > 1.0  # the pose found is wrong
    assert not res.accepted
    assert "unjudged: the fine fit moved the part" in res.message
    assert "from the best hypothesis" in res.message
