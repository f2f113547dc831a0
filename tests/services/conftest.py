"""Shared inputs of the services tests: one small simulated run, computed once."""

from __future__ import annotations

import pytest

from services.workflows import SimulatedRun, SimulationSettings, simulate


@pytest.fixture(scope="session")
def small_run() -> SimulatedRun:
    """30 physical poses and 8 held out on the seed paper's cell, noisy, seed 3."""
    return simulate(SimulationSettings(poses=30, holdout=8, seed=3))
