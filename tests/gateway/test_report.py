"""The calibration report: written by ``grindcell report``, rendered by headless Chromium."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from fake_bus import LocalCell
from typer.testing import CliRunner

from libcal.simulation import paper_cell
from schemas.jobs import ResultEvent, StartCalibration
from services.calibration_solver.handlers import JobControl, run_job
from services.cli.main import app
from services.io import save_document

FIGURES = ("plot-centres", "plot-residuals", "plot-histogram", "plot-correlation")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A raw-scan calibration run by the solver's job function: (result file, dataset file)."""
    tmp = tmp_path_factory.mktemp("report")
    job = StartCalibration(job_id="r1", plan=16, seed=2)
    event = run_job(job, LocalCell(), paper_cell()[1], tmp / "runs", lambda m: None, JobControl())
    assert isinstance(event, ResultEvent) and event.result is not None, event.error
    save_document(tmp / "result.json", event.result)
    return tmp / "result.json", Path(event.dataset or "")


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        pytest.skip("chromium is not installed (scripts/setup.sh installs Debian's chromium)")
    return found


def test_cli_writes_the_report_and_chromium_renders_it(run: tuple[Path, Path], tmp_path: Path) -> None:
    result, dataset = run
    page = tmp_path / "report.html"
    out = CliRunner().invoke(app, ["report", str(result), "--dataset", str(dataset), "-o", str(page)])
    assert out.exit_code == 0, out.output
    html = page.read_text()
    assert all(f'id="{f}"' in html for f in FIGURES) and html.count("<svg") >= 4
    assert 'id="paper-table"' in html and "after: calibrated" in html and 'id="parameter-table"' in html

    browser = _chromium()
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
    ]
    dom = subprocess.run(
        [browser, *flags, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=60
    )
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert all(f'id="{f}"' in dom.stdout for f in FIGURES) and dom.stdout.count("<svg") >= 4
    shot = tmp_path / "report.png"
    subprocess.run(
        [browser, *flags, f"--screenshot={shot}", "--window-size=1200,2400", page.as_uri()],
        capture_output=True,
        timeout=60,
        check=True,
    )
    pixels = matplotlib.image.imread(shot)
    assert pixels.shape[:2] == (2400, 1200) and float(np.std(pixels[..., :3])) > 0.05  # not a blank page


def test_report_without_scans_says_what_is_missing(run: tuple[Path, Path], tmp_path: Path) -> None:
    result, _ = run
    page = tmp_path / "r.html"
    assert CliRunner().invoke(app, ["report", str(result), "-o", str(page)]).exit_code == 0
    html = page.read_text()
    assert "without the run's raw scans" in html and 'id="plot-residuals"' in html
    assert 'id="plot-centres"' not in html and 'data-verdict="none"' in html


def test_bad_result_file_exits_2(tmp_path: Path) -> None:
    (tmp_path / "bad.json").write_text("{}")
    out = CliRunner().invoke(app, ["report", str(tmp_path / "bad.json"), "-o", str(tmp_path / "x.html")])
    assert out.exit_code == 2 and not (tmp_path / "x.html").exists()
