"""The ``grindcell`` command end to end on small inputs, with real files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import libcal
from schemas import CalibrationDataset, CalibrationResultDocument, GroundTruth
from services.cli.main import app
from services.io import load_document

runner = CliRunner()


def _run(*args: str | Path) -> tuple[int, str, str]:
    result = runner.invoke(app, [str(a) for a in args])
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 30-pose dataset with 8 held-out poses, written by ``grindcell simulate``."""
    out = tmp_path_factory.mktemp("sim") / "run.json"
    code, stdout, stderr = _run("simulate", "-o", out, "--poses", 30, "--holdout", 8, "--seed", 5)
    assert code == 0, stderr
    assert "[1/2] simulating 30 + 8 physical poses" in stderr
    assert f"wrote {out}" in stdout
    return out


def test_simulate_writes_dataset_truth_and_holdout(simulated: Path) -> None:
    dataset = load_document(simulated, CalibrationDataset)
    holdout = load_document(simulated.with_name("run.holdout.json"), CalibrationDataset)
    truth = load_document(simulated.with_name("run.truth.json"), GroundTruth)
    assert len(dataset.observations) == 30 and len(holdout.observations) == 8
    assert dataset.prior is None and dataset.observations[0].T_B_E is not None
    assert (truth.seed, truth.noise.repeatability) == (5, 0.11)


def test_calibrate_then_evaluate(simulated: Path, tmp_path: Path) -> None:
    result_path = tmp_path / "result.json"
    code, stdout, stderr = _run("calibrate", simulated, "-o", result_path)
    assert code == 0, stderr
    # What a person reads: the bound named as such, the noise said to be estimated, no jargon.
    assert "; expected held-out RMS " in stdout and "mm (Cramér–Rao bound, these poses)" in stdout
    assert "reduced chi" not in stdout and "estimated from the residuals (VCE)" in stdout
    code, stdout, stderr = _run("calibrate", simulated, "-o", result_path, "--json")
    summary = json.loads(stdout)
    # Modified DH and the tilt β2 of axes 2–3: 27 of 34 parameters.
    assert code == 0 and len(summary["identified"]) == summary["rank"] == 27 and summary["parameters"] == 34
    doc = load_document(result_path, CalibrationResultDocument)
    assert (
        summary["expected_holdout_rms"] == doc.expected_holdout_rms and summary["fit_rms"] == doc.residual_rms
    )
    assert doc.fit_check is not None and summary["fit_check"] == doc.fit_check.model_dump(mode="json")
    assert doc.expected_holdout_rms is not None and 0 < doc.expected_holdout_rms < doc.residual_rms
    assert doc.method == "identified" and doc.converged
    assert doc.software_version == libcal.__version__
    assert len(doc.calibrated.robot.rows) == 6 and len(doc.residuals) == 30

    holdout = simulated.with_name("run.holdout.json")
    truth = simulated.with_name("run.truth.json")
    code, stdout, stderr = _run("evaluate", result_path, holdout, "--json", "--truth", truth)
    assert code == 0, stderr
    figures = json.loads(stdout)
    assert figures["reference"] == "true" and figures["calibrated"]["n"] == 8
    assert figures["calibrated"]["rms"] < 0.1 < figures["prior"]["rms"]

    code, stdout, stderr = _run("evaluate", result_path, simulated, "--json")
    assert code == 0 and json.loads(stdout)["reference"] == "measured"
    assert "fit residuals, not held-out figures" in stderr


def test_calibrate_with_options(simulated: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    code, _, stderr = _run("calibrate", simulated, "-o", out, "--robust", "huber", "--fix", "a2")
    assert code == 0, stderr
    doc = load_document(out, CalibrationResultDocument)
    assert "a2" not in doc.identified
    assert any(f.name == "a2" and "on request" in f.reason for f in doc.fixed)
    # The one-step paper method is not a least-squares fit: on 30 physical poses its residuals are
    # several times the noise, a NO-GO (exit 3, nothing written) unless accepted.
    out.unlink()
    code, _, stderr = _run("calibrate", simulated, "-o", out, "--method", "paper")
    assert code == 3 and "NO-GO chi2-inconsistent" in stderr and not out.exists()
    assert "NO-GO not-converged" not in stderr  # one step is "not iterated", not a failed iteration
    code, stdout, stderr = _run(
        "calibrate", simulated, "-o", out, "--method", "paper", "--accept-warnings", "--json"
    )
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert (summary["method"], summary["iterated"], summary["iterations"]) == ("paper", False, 1)
    assert summary["fit_check"]["verdict"] == "no-go" and summary["fit_check"]["accepted_warnings"]
    assert summary["expected_holdout_rms"] is None and summary["output"] == str(out)
    doc = load_document(out, CalibrationResultDocument)
    assert doc.method == "paper" and doc.fit_check is not None and doc.fit_check.verdict == "no-go"
    assert not doc.iterated and doc.expected_holdout_rms is None
    assert all(f.reason.startswith("minimum-norm value") for f in doc.fixed if f.name != "beta2")
    assert [f.reason for f in doc.fixed if f.name == "beta2"] == [
        "held at the prior: the paper's model has no tilt β (modified DH only)"
    ]


def test_calibrate_leaves_a_blunder_out_and_says_so(simulated: Path, tmp_path: Path) -> None:
    data = json.loads(simulated.read_text())
    blunder = data["observations"][3]
    blunder["centre_S"] = [blunder["centre_S"][0] + 3.0, *blunder["centre_S"][1:]]
    blundered = tmp_path / "blunder.json"
    blundered.write_text(json.dumps(data))
    out = tmp_path / "r.json"
    code, stdout, stderr = _run("calibrate", blundered, "-o", out, "--json")
    summary = json.loads(stdout)
    assert code == 0 and summary["poses"] == 29 and summary["fit_check"]["verdict"] == "go"
    assert [o["index"] for o in summary["outliers"]] == [3]
    assert summary["outliers"][0]["reason"].startswith("gross error: residual ")
    doc = load_document(out, CalibrationResultDocument)
    assert [o.id for o in doc.outliers] == [blunder["id"]] and doc.outliers[0].residual_mm > 2.5
    assert doc.residual_rms < 0.1 and len(doc.residuals) == 30
    # Kept in the fit, the blunder makes the fit a NO-GO: its χ² is far above the noise.
    out.unlink()
    code, stdout, stderr = _run("calibrate", blundered, "-o", out, "--no-outlier-rejection")
    assert code == 3 and "NO-GO chi2-inconsistent" in stderr and not out.exists()
    code, stdout, stderr = _run("calibrate", blundered, "-o", out, "--no-outlier-rejection", "--json")
    refused = json.loads(stdout)
    assert code == 3 and refused["output"] is None and refused["outliers"] == [] and not out.exists()
    assert [r["name"] for r in refused["fit_check"]["reasons"]] == ["chi2-inconsistent"]
    assert refused["fit_check"]["p_value"] < refused["fit_check"]["alpha"]
    code, stdout, stderr = _run(
        "calibrate", blundered, "-o", out, "--no-outlier-rejection", "--accept-warnings", "--json"
    )
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert summary["outliers"] == [] and summary["poses"] == 30 and summary["fit_check"]["accepted_warnings"]
    doc = load_document(out, CalibrationResultDocument)
    assert doc.outliers == () and doc.residual_rms > 0.3
    code, _, stderr = _run("calibrate", blundered, "-o", out, "--method", "paper", "--no-outlier-rejection")
    assert code == 2 and "--no-outlier-rejection apply to 'identified' only" in stderr


def test_compare_three_methods() -> None:
    code, stdout, stderr = _run("compare", "--poses", 40, "--holdout", 10, "--json", "--seed", 2)
    assert code == 0, stderr
    rows = {r["method"]: r for r in json.loads(stdout)}
    assert set(rows) == {"identified", "paper", "reference-6"}
    assert rows["identified"]["heldout"]["rms"] < rows["reference-6"]["heldout"]["rms"]
    assert "[4/4] calibrating with reference-6" in stderr


def test_demo_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    code, stdout, stderr = _run("demo", "--output-dir", out, "--poses", 30, "--holdout", 8)
    assert code == 0, stderr
    for name in ("dataset", "holdout", "truth", "result"):
        assert (out / f"{name}.json").is_file()
        assert str(out / f"{name}.json") in stdout
    assert "vs true centres" in stdout and "[4/4]" in stderr


def test_bad_file_exits_2_with_one_line(simulated: Path, tmp_path: Path) -> None:
    data = json.loads(simulated.read_text(encoding="utf-8"))
    data["observations"][1]["q"] = "x"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    code, stdout, stderr = _run("calibrate", bad, "-o", tmp_path / "r.json")
    assert code == 2 and stdout == ""
    errors = [line for line in stderr.splitlines() if line.startswith("grindcell: error:")]
    assert errors == [f"grindcell: error: {bad}: observations[1].q: Input should be a valid tuple"]
    assert "Traceback" not in stderr and not (tmp_path / "r.json").exists()


def test_degenerate_data_exits_2(simulated: Path, tmp_path: Path) -> None:
    code, _, stderr = _run("calibrate", simulated, "-o", tmp_path / "r.json", "--method", "x")
    assert code == 2 and "is not one of" in stderr
    code, _, stderr = _run("calibrate", simulated, "-o", tmp_path / "r.json", "--method", "reference-6")
    assert code == 2
    assert f"grindcell: error: {simulated}: pairs: reference-6 needs equal flange" in stderr


def test_version_and_module_entry_point() -> None:
    code, stdout, _ = _run("--version")
    assert code == 0 and stdout.strip() == f"grindcell {libcal.__version__}"
    proc = subprocess.run(
        [sys.executable, "-m", "services.cli.main", "--version"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert proc.stdout.strip() == f"grindcell {libcal.__version__}"
