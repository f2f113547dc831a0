"""The vendor-export scanner against an emulated scanner software (a real process): the trigger
handshake, the timeout as a clear error within 2 s with nothing kept, and the next scan working."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from libcal.fitting import fit_sphere
from services.bus import Refused
from services.scanner_adapter.export_folder import ExportFolderScanner

CENTRE = (5.0, -3.0, 250.0)


@contextmanager
def vendor(folder: Path, *args: str) -> Iterator[None]:
    cmd = [
        sys.executable,
        "-m",
        "emulators.scanner_export",
        str(folder),
        "--centre",
        *map(str, CENTRE),
        *args,
    ]
    proc = subprocess.Popen(cmd)
    try:
        yield
    finally:
        proc.terminate()
        proc.wait(5)


@pytest.mark.parametrize("fmt", ["ply", "csv"])
def test_each_trigger_is_answered_by_its_scan(tmp_path: Path, fmt: str) -> None:
    scanner = ExportFolderScanner(tmp_path, timeout=30.0)  # the first answer waits for the process
    with vendor(tmp_path, "--format", fmt):
        points, name = scanner.scan("r1", {"q": [0.0] * 6})
        assert name == f"000001.{fmt}"
        fit = fit_sphere(points, np.random.default_rng(0))
        assert np.abs(fit.centre - CENTRE).max() < 0.01
        assert scanner.scan("r2")[1] == f"000002.{fmt}"
    assert not list(tmp_path.glob("*.trigger"))  # triggers are withdrawn once answered


def test_a_missed_trigger_times_out_clearly_and_the_next_scan_works(tmp_path: Path) -> None:
    (tmp_path / "000007.ply").write_text("left by an earlier session")  # numbering continues after it
    scanner = ExportFolderScanner(tmp_path, timeout=30.0)
    with vendor(tmp_path, "--ignore", "9"):
        assert scanner.scan("warm-up")[1] == "000008.ply"
        scanner.timeout = 1.0
        t0 = time.monotonic()
        with pytest.raises(Refused, match=r"no scan file 000009\.<ply\|pcd.*within 1\.0 s of trigger 000009"):
            scanner.scan("missed")
        assert time.monotonic() - t0 < 2.0
        assert not (tmp_path / "000009.trigger").exists()
        points, name = scanner.scan("next")
        assert name == "000010.ply" and len(points) > 100


def test_the_trigger_carries_the_request_and_the_pose(tmp_path: Path) -> None:
    scanner = ExportFolderScanner(tmp_path, timeout=0.3)
    seen: list[dict[str, object]] = []

    def answer() -> None:
        while not (trigger := tmp_path / "000001.trigger").exists():
            time.sleep(0.005)
        seen.append(json.loads(trigger.read_text()))
        np.save(tmp_path / "000001.npy", np.zeros((1, 2)))  # wrong shape: the reader's problem is named

    threading.Thread(target=answer).start()
    with pytest.raises(Refused, match=r"export-folder: trigger 000001: .*000001\.npy"):
        scanner.scan("r9", {"q": [0.1] * 6})
    assert seen == [{"trigger": 1, "request_id": "r9", "pose": {"q": [0.1] * 6}}]


def test_a_missing_folder_is_refused() -> None:
    with pytest.raises(ValueError, match="scanner_export_dir: /nonexistent/x is not a folder"):
        ExportFolderScanner(Path("/nonexistent/x"))
