"""The own-cell walkthrough of docs/own_cell.md, as a user runs it: one ``grindcell`` process per
step, on a KR210's vendor table (standard DH, degrees) and CSVs of measured centres (KUKA readings
in degrees) that an independent generator made (``kr210_cell``), judged against that generator's
truth — no Python written by the user, none of grindcell's code in the making of the data."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from kr210_cell import (
    SPHERE_ON_FLANGE,
    make_cell,
    measure,
    sphere_poses,
    write_measurements,
    write_vendor_table,
)

from libcal import CellModel
from services.io import load_result


def grindcell(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``grindcell args…`` as its own process in ``cwd``, as a user types it."""
    return subprocess.run(
        [sys.executable, "-m", "services.cli.main", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        check=False,
    )


@pytest.fixture(scope="module")
def user_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, np.ndarray]:
    """The user's folder: the vendor table, 80 measured poses and 60 held-out ones."""
    folder = tmp_path_factory.mktemp("kr210_cell")
    rng = np.random.default_rng(2026)
    cell = make_cell(rng)
    train = sphere_poses(cell.nominal, cell.T_S_B, 80, rng)
    held = sphere_poses(cell.nominal, cell.T_S_B, 60, rng)
    write_vendor_table(folder / "kr210_table.csv")
    write_measurements(folder / "measured.csv", cell, train, measure(cell, train, rng))
    write_measurements(folder / "holdout.csv", cell, held, measure(cell, held, rng))
    return folder, cell, held


def test_walkthrough_from_vendor_table_and_csv_to_a_verified_calibration(
    user_files: tuple[Path, object, np.ndarray],
) -> None:
    folder, cell, held = user_files
    steps = [
        (
            "robot", "new", "--table", "kr210_table.csv", "--convention", "standard", "--length-unit", "mm",
            "--angle-unit", "deg", "--name", "kr210-cell-7", "--source", "KUKA KR210 R2700 data sheet",
            "-o", "kr210.json",
        ),
        ("robot", "validate", "kr210.json"),
        ("dataset", "import", "measured.csv", "--robot", "kr210.json", "-o", "dataset.json"),
        ("dataset", "import", "holdout.csv", "--robot", "kr210.json", "-o", "holdout.json"),
        ("calibrate", "dataset.json", "-o", "result.json"),
        ("verify", "result.json", "dataset.json", "--holdout", "holdout.json", "-o", "verified.json"),
    ]  # fmt: skip
    for step in steps:
        done = grindcell(folder, *step)
        assert done.returncode == 0, f"grindcell {' '.join(step)}: {done.stderr}{done.stdout}"
    robot = json.loads((folder / "kr210.json").read_text())
    assert [row["direction"] for row in robot["rows"]] == [-1, 1, 1, -1, 1, -1]
    report = json.loads(grindcell(folder, "robot", "validate", "kr210.json", "--json").stdout)
    assert len(report["identified"]) == report["rank"] == 27 and len(report["fixed"]) == 34 - 27

    # Judged against the independent truth: predicted centres at held-out poses.
    result, _ = load_result(folder / "verified.json")
    model: CellModel = result.model
    error = np.linalg.norm(model.predict_centres(held) - cell.true_centres(held), axis=1)
    rms = float(np.sqrt(np.mean(error**2)))
    nominal_error = np.linalg.norm(
        np.array([(cell.T_S_B @ cell.nominal.flange(q) @ np.append(SPHERE_ON_FLANGE, 1))[:3] for q in held])
        - cell.true_centres(held),
        axis=1,
    )
    assert rms < 0.05, f"held-out RMS against the truth {rms:.4f} mm"
    assert float(np.sqrt(np.mean(nominal_error**2))) > 1.0  # the vendor model alone is mm off
    verdict = json.loads((folder / "verified.json").read_text())
    assert verdict["acceptance"]["accepted"] is True
