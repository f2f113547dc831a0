"""A coarse 900 mm blade, its prepared registration model, and scan poses in the seed's cell."""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel
from libcal.blade import Blade, nuclear_blade
from libcal.path import blade_scan_poses, nominal_blade_clamping
from libcal.registration import RegistrationModel, prepare_model
from libcal.simulation import BladeScanner


@pytest.fixture(scope="session")
def small_scanner() -> BladeScanner:
    """A small ray grid: about 35k points over the four views."""
    return BladeScanner(n_x=200, n_y=120)


@pytest.fixture(scope="session")
def blade() -> Blade:
    return nuclear_blade(n_span=60, n_chord=40)


@pytest.fixture(scope="session")
def blade_model(blade: Blade) -> RegistrationModel:
    return prepare_model(blade.mesh, np.random.default_rng(1), spacing=1.5)


@pytest.fixture(scope="session")
def scan_poses(paper: tuple[CellModel, CellModel], blade: Blade) -> np.ndarray:
    return blade_scan_poses(paper[1], blade, nominal_blade_clamping())
