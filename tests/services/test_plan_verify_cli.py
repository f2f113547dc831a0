"""``grindcell plan``, ``simulate --plan``, ``verify`` and ``recheck`` end to end, with real files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import RunFiles, run_cli

from libcal.planning import in_collision
from schemas import CalibrationDataset, CalibrationResultDocument, GroundTruth, PosePlan, RecheckReport
from services.io import (
    data_to_dataset,
    load_dataset,
    load_document,
    load_plan,
    result_content_sha256,
    save_document,
)
from services.workflows import SimulatedRun


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    code, stdout, stderr = run_cli(
        "plan", "--poses", 20, "--candidates", 300, "--seed", 4, "-o", out, "--json"
    )
    assert code == 0, stderr
    assert "[1/2] planning 20 poses on abb-irb6650s" in stderr
    planned = json.loads(stdout)
    assert (planned["poses"], planned["criterion"], planned["output"]) == (20, "i", str(out))
    doc = load_document(out, PosePlan)  # what the command said is what the file holds
    assert planned["predicted_rms"] == doc.predicted_rms and tuple(planned["identified"]) == doc.identified
    assert [p["sigma"] for p in planned["predicted_std"]] == pytest.approx(doc.predicted_std, rel=1e-12)
    assert set(planned["obstacles"]) == {b.name for b in doc.obstacles}
    limit = {"mm": planned["limits"]["length_mm"], "rad": planned["limits"]["angle_rad"]}
    over = [p["name"] for p in planned["predicted_std"] if p["sigma"] > limit[p["unit"]]]
    assert planned["over"] == over and all(f"warning: {name}: σ " in stderr for name in over)
    return out


def test_plan_file_holds_collision_free_targets_and_the_prediction(plan_file: Path) -> None:
    data, doc = load_plan(plan_file)
    assert len(doc.targets) == 20 and doc.targets[0].id == "p000"
    assert {b.name for b in doc.obstacles} == {"scanner_housing", "floor", "belt_grinder"}
    assert doc.criterion == "i" and len(doc.identified) == 27 and doc.seed == 4
    assert 0.0 < doc.predicted_rms < 0.1 and doc.sigma == pytest.approx(0.0339, abs=1e-4)
    assert data.nominal.robot.within_limits(data.q).all()
    assert not in_collision(data.nominal, data.q, data.obstacles).any()
    assert data.volume.contains(data.nominal.predict_centres(data.q), margin=29.9).all()


def test_plan_ur10_has_no_obstacles_and_d_criterion(tmp_path: Path) -> None:
    out = tmp_path / "ur.json"
    code, _, stderr = run_cli(
        "plan", "--robot", "ur10", "--poses", 15, "--candidates", 200, "--criterion", "d", "-o", out
    )
    assert code == 0, stderr
    doc = load_document(out, PosePlan)
    assert doc.robot.name == "ur10" and doc.obstacles == () and doc.criterion == "d"


def test_plan_refuses_too_few_poses(tmp_path: Path) -> None:
    code, _, stderr = run_cli("plan", "--poses", 5, "--candidates", 100, "-o", tmp_path / "p.json")
    assert code == 2 and "grindcell: error: n_poses:" in stderr
    assert not (tmp_path / "p.json").exists()


def test_simulate_measures_at_the_planned_poses(plan_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "run.json"
    code, _, stderr = run_cli("simulate", "--plan", plan_file, "-o", out, "--holdout", 5, "--seed", 1)
    assert code == 0, stderr
    assert "simulating 20 + 5 planned poses on abb-irb6650s" in stderr
    data, _ = load_dataset(out)
    plan, _ = load_plan(plan_file)
    np.testing.assert_array_equal(data.observations.q, plan.q)
    assert load_document(out.with_name("run.truth.json"), GroundTruth).pose_set == "planned"
    assert len(load_document(out.with_name("run.holdout.json"), CalibrationDataset).observations) == 5


def test_simulate_runs_a_plan_of_a_robot_that_is_not_built_in(plan_file: Path, tmp_path: Path) -> None:
    # A plan names its robot by its model; any robot simulates, with random DH errors as truth.
    data = json.loads(plan_file.read_text(encoding="utf-8"))
    data["robot"]["name"] = "kuka-kr16"
    other = tmp_path / "plan.json"
    other.write_text(json.dumps(data), encoding="utf-8")
    out = tmp_path / "run.json"
    code, _, stderr = run_cli("simulate", "--plan", other, "-o", out)
    assert code == 0, stderr
    truth = load_document(out.with_name("run.truth.json"), GroundTruth)
    assert truth.robot_name == "kuka-kr16" and truth.pose_set == "planned"
    seed_truth = run_cli("simulate", "--plan", plan_file, "-o", tmp_path / "seed.json")
    assert seed_truth[0] == 0
    paper = load_document(tmp_path / "seed.truth.json", GroundTruth)
    assert truth.cell.robot.rows != paper.cell.robot.rows  # random errors, not Table II
    assert truth.cell.T_S_B == paper.cell.T_S_B  # the plan's set-up places both


def test_verify_records_the_verdict_in_a_copy(run_files: RunFiles) -> None:
    original = load_document(run_files.result, CalibrationResultDocument)
    verified = load_document(run_files.verified, CalibrationResultDocument)
    assert original.acceptance is None and original.holdout is None
    assert verified.acceptance is not None and verified.acceptance.accepted
    names = {c.name for c in verified.acceptance.checks}
    assert {"converged", "holdout_rms", "holdout_max", "residual_rms", "condition_number"} <= names
    assert verified.acceptance.thresholds.holdout_rms_max == 0.08
    held = verified.holdout
    assert held is not None and held.kfold_k == 5 and len(held.kfold_folds) == 5
    assert held.kfold is not None and held.kfold.n == 30
    assert held.holdout is not None and held.holdout.n == 8
    # Everything else is the original calibration.
    assert verified.parameters == original.parameters and verified.created == original.created


def test_verify_text_and_json(run_files: RunFiles) -> None:
    code, stdout, _ = run_cli("verify", run_files.result, run_files.dataset, "--k", 3)
    assert code == 0
    assert stdout.splitlines()[0].startswith("k-fold (k = 3), measured")
    assert "verdict      GO: accepted" in stdout
    code, stdout, _ = run_cli("verify", run_files.result, run_files.dataset, "--json")
    out = json.loads(stdout)
    assert code == 0 and out["accepted"] and out["holdout"]["kfold_k"] == 5


def test_verify_rejects_against_strict_thresholds_with_exit_1(run_files: RunFiles, tmp_path: Path) -> None:
    limits = tmp_path / "limits.json"
    limits.write_text(
        json.dumps({"schema_id": "grindcell.acceptance-thresholds/1", "holdout_max_max": None}),
        encoding="utf-8",
    )
    out = tmp_path / "rejected.json"
    code, stdout, _ = run_cli(
        "verify",
        run_files.result,
        run_files.dataset,
        "--thresholds-file",
        limits,
        "--holdout-rms-max",
        0.001,
        "-o",
        out,
        "--json",
    )
    verdict = json.loads(stdout)
    assert code == 1 and not verdict["accepted"]
    failed = [c["name"] for c in verdict["acceptance"]["checks"] if not c["passed"]]
    assert failed == ["holdout_rms"]
    acc = load_document(out, CalibrationResultDocument).acceptance
    assert acc is not None and not acc.accepted
    assert acc.thresholds.holdout_rms_max == 0.001 and acc.thresholds.holdout_max_max is None
    assert "holdout_max" not in {c.name for c in acc.checks}


def test_verify_refuses_bad_thresholds(run_files: RunFiles, tmp_path: Path) -> None:
    limits = tmp_path / "limits.json"
    limits.write_text(json.dumps({"schema_id": "grindcell.acceptance-thresholds/1", "rms": 1}), "utf-8")
    code, _, stderr = run_cli("verify", run_files.result, run_files.dataset, "--thresholds-file", limits)
    assert code == 2 and f"{limits}: rms: Extra inputs are not permitted" in stderr
    code, _, stderr = run_cli("verify", run_files.result, run_files.dataset, "--residual-rms-max", 0)
    assert code == 2 and "--residual-rms-max: must be positive" in stderr


def test_verify_warns_on_another_dataset(run_files: RunFiles) -> None:
    code, _, stderr = run_cli("verify", run_files.result, run_files.holdout, "--k", 2)
    assert f"{run_files.holdout} is not the dataset" in stderr
    assert code == 2 and "observations:" in stderr  # 4 poses a fold cannot identify 26 parameters


def _drifted(run: SimulatedRun, path: Path) -> Path:
    """The hold-out scans with the scanner shifted 0.1 mm along y of {S}."""
    assert run.holdout is not None
    data = data_to_dataset(run.holdout).model_dump(mode="json")
    for o in data["observations"]:
        o["centre_S"][1] += 0.1
    save_document(path, CalibrationDataset.model_validate(data))
    return path


def test_recheck_exit_codes_on_an_unchanged_and_a_drifted_cell(
    small_run: SimulatedRun, run_files: RunFiles, tmp_path: Path
) -> None:
    report = tmp_path / "recheck.json"
    code, stdout, stderr = run_cli("recheck", run_files.verified, run_files.holdout, "-o", report)
    assert code == 0, stderr
    assert "no significant change" in stdout
    doc = load_document(report, RecheckReport)
    assert not doc.drift_detected and doc.n == 8 and doc.dof == 24 and doc.p_value >= 0.01
    verified = load_document(run_files.verified, CalibrationResultDocument)
    assert doc.calibration.sha256 == result_content_sha256(verified)

    drifted = _drifted(small_run, tmp_path / "drifted.json")
    code, stdout, _ = run_cli("recheck", run_files.verified, drifted, "--json", "--sigma", 0.034)
    assert code == 1
    out = json.loads(stdout)
    assert out["drift_detected"] and out["p_value"] < 0.01 and out["sigma"] == 0.034
    assert abs(out["offset_S"][1] - 0.1) < 3 * out["offset_sigma_S"][1]


def test_recheck_refuses_bad_alpha(run_files: RunFiles) -> None:
    code, _, stderr = run_cli("recheck", run_files.result, run_files.holdout, "--alpha", 1.0)
    assert code == 2 and "alpha" in stderr
