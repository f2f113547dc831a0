"""Shared fixtures for the libcal tests: the seed's cell, a UR10 cell, pose sets."""

from __future__ import annotations

import numpy as np
import pytest

from libcal import CellModel, MeasurementVolume
from libcal.planning import physical_poses
from libcal.simulation import paper_cell, ur10_cell


@pytest.fixture(scope="session")
def paper() -> tuple[CellModel, CellModel]:
    return paper_cell()


@pytest.fixture(scope="session")
def ur10() -> tuple[CellModel, CellModel]:
    return ur10_cell(np.random.default_rng(5))


@pytest.fixture(scope="session")
def volume() -> MeasurementVolume:
    return MeasurementVolume()


@pytest.fixture(scope="session")
def paper_poses(paper: tuple[CellModel, CellModel], volume: MeasurementVolume) -> np.ndarray:
    """80 physical fitting poses and 200 held-out ones for the seed's cell, (280, 6) rad."""
    return physical_poses(paper[1], volume, 280, np.random.default_rng(42))
