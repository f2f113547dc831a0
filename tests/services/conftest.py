"""Shared inputs of the services tests: one small simulated run and its files, computed once."""

from __future__ import annotations

import pytest
from cli_helpers import RunFiles, run_cli

from services.io import data_to_dataset, save_document
from services.workflows import SimulatedRun, SimulationSettings, simulate


@pytest.fixture(scope="session")
def small_run() -> SimulatedRun:
    """30 physical poses and 8 held out on the seed paper's cell, noisy, seed 3."""
    return simulate(SimulationSettings(poses=30, holdout=8, seed=3))


@pytest.fixture(scope="session")
def run_files(small_run: SimulatedRun, tmp_path_factory: pytest.TempPathFactory) -> RunFiles:
    """The dataset, hold-out set, result (``grindcell calibrate``) and verified result
    (``grindcell verify -o``) of ``small_run``."""
    d = tmp_path_factory.mktemp("run")
    assert small_run.holdout is not None
    files = RunFiles(d / "run.json", d / "holdout.json", d / "result.json", d / "verified.json")
    save_document(files.dataset, data_to_dataset(small_run.train))
    save_document(files.holdout, data_to_dataset(small_run.holdout))
    code, _, stderr = run_cli("calibrate", files.dataset, "-o", files.result)
    assert code == 0, stderr
    code, _, stderr = run_cli(
        "verify", files.result, files.dataset, "--holdout", files.holdout, "-o", files.verified
    )
    assert code == 0, stderr
    return files
