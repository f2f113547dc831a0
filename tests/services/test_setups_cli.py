"""Any robot, any set-up, end to end through ``grindcell``: a robot file no built-in cell knows,
``setup new``, ``plan`` and ``simulate`` with it, σ predicted and warned of, bad set-ups refused."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import run_cli, tree

from libcal.planning import CellSetup, scanner_looking_at
from schemas import GroundTruth, PosePlan
from schemas.setup import CellSetupDocument
from services.io import load_document, load_setup, save_document, setup_to_document

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "libcal"))
from test_precision import KR210_LIKE  # the robot table typed there, in one place


@pytest.fixture(scope="module")
def robot_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("robot") / "kr210-like.json"
    path.write_text(json.dumps(KR210_LIKE), encoding="utf-8")
    return path


@pytest.mark.parametrize("command", ["simulate", "plan", "compare", "demo", "setup new"])
def test_help_lists_the_built_in_robots_and_says_a_file_will_do(command: str) -> None:
    code, stdout, _ = run_cli(*command.split(), "--help")
    text = " ".join(stdout.split())
    assert code == 0 and "abb-irb6650s" in text and "ur10" in text and "or a robot file" in text


def test_simulate_and_calibrate_a_robot_file_in_the_generic_setup(robot_file: Path, tmp_path: Path) -> None:
    run = tmp_path / "run.json"
    code, _, stderr = run_cli(
        "simulate", "--robot", robot_file, "--poses", 60, "--holdout", 20, "--seed", 2, "-o", run
    )
    assert code == 0, stderr
    assert f"physical poses on {robot_file}" in stderr
    truth = load_document(run.with_name("run.truth.json"), GroundTruth)
    assert truth.robot_name == "test-kr210-like"
    result = tmp_path / "result.json"
    code, stdout, stderr = run_cli("calibrate", run, "-o", result, "--json")
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert summary["converged"] and summary["warnings"] == [] and "warning:" not in stderr
    code, stdout, stderr = run_cli(
        "evaluate",
        result,
        run.with_name("run.holdout.json"),
        "--truth",
        run.with_name("run.truth.json"),
        "--json",
    )
    assert code == 0, stderr
    figures = json.loads(stdout)
    assert figures["calibrated"]["rms"] < 0.05 < figures["prior"]["rms"]


def test_setup_new_then_plan_and_simulate_with_it(robot_file: Path, tmp_path: Path) -> None:
    setup = tmp_path / "setup.json"
    code, stdout, stderr = run_cli(
        "setup",
        "new",
        "--robot",
        robot_file,
        "--scanner-at",
        "2000,300,900",
        "--look-at",
        "1750,250,700",
        "--far",
        400,
        "--obstacle",
        "fence:0,-1800,500:2000,50,500",
        "-o",
        setup,
    )
    assert code == 0, stderr
    assert "scanner      at (2000.0, 300.0, 900.0) mm" in stdout
    made, doc = load_setup(setup)
    assert doc.robot_name == "test-kr210-like" and made.volume.far == 400.0
    assert [b.name for b in made.obstacles] == ["fence"]
    # The scanner stands where it was put and looks at the point given.
    T_B_S = np.linalg.inv(made.T_S_B)
    np.testing.assert_allclose(T_B_S[:3, 3], [2000.0, 300.0, 900.0])
    look = np.array([1750.0, 250.0, 700.0]) - [2000.0, 300.0, 900.0]
    np.testing.assert_allclose(T_B_S[:3, 2], look / np.linalg.norm(look), atol=1e-12)

    plan = tmp_path / "plan.json"
    code, stdout, stderr = run_cli(
        "plan", "--robot", robot_file, "--setup", setup, "--poses", 30, "--candidates", 300, "-o", plan
    )
    assert code == 0, stderr
    assert "predicted σ of each parameter before moving" in stdout and "obstacles    fence" in stdout
    pdoc = load_document(plan, PosePlan)
    assert pdoc.robot.name == "test-kr210-like" and pdoc.volume.far == 400.0
    assert pdoc.predicted_std is not None and len(pdoc.predicted_std) == len(pdoc.identified)
    assert np.allclose(pdoc.prior.T_S_B, made.T_S_B)
    # σ shown in mm and rad, with degrees and arcseconds beside the radians.
    assert " mm" in stdout and " rad " in stdout and "″" in stdout and "°" in stdout

    code, stdout, stderr = run_cli("check-poses", plan, "--json")
    assert code == 0, stderr
    checked = json.loads(stdout)
    assert checked["ok"] and checked["over"] == [] and checked["poses"] == 30
    by_name = {p["name"]: p["sigma"] for p in checked["parameters"]}
    assert by_name == pytest.approx(dict(zip(pdoc.identified, pdoc.predicted_std, strict=True)), rel=1e-9)

    run = tmp_path / "run.json"
    code, _, stderr = run_cli("simulate", "--plan", plan, "-o", run)
    assert code == 0, stderr
    assert load_document(run.with_name("run.truth.json"), GroundTruth).robot_name == "test-kr210-like"


def _pinned_wrist(dataset: Path, out: Path) -> Path:
    """The dataset with joint 6 turned by ±6° at most (the measured centres left as they are)."""
    data = json.loads(dataset.read_text(encoding="utf-8"))
    rng = np.random.default_rng(0)
    for obs in data["observations"]:
        obs["q"][5] = 0.4 + float(rng.uniform(-0.1, 0.1))
    out.write_text(json.dumps(data), encoding="utf-8")
    return out


def test_check_poses_warns_of_a5_when_joint_6_barely_turns(tmp_path: Path) -> None:
    run = tmp_path / "ur.json"
    assert run_cli("simulate", "--robot", "ur10", "--poses", 40, "-o", run)[0] == 0
    code, stdout, stderr = run_cli("check-poses", run, "--json")
    assert code == 0 and json.loads(stdout)["ok"], stderr
    poor = _pinned_wrist(run, tmp_path / "poor.json")
    code, stdout, stderr = run_cli("check-poses", poor, "--json")
    assert code == 1
    assert "a5" in json.loads(stdout)["over"]
    assert "warning: a5: σ " in stderr and "is above 1.0000 mm" in stderr
    code, stdout, _ = run_cli(
        "check-poses", poor, "--max-length-sigma", 100, "--max-angle-sigma", 1, "--json"
    )
    assert code == 0 and json.loads(stdout)["ok"] and json.loads(stdout)["over"] == []


def test_calibrate_warns_from_the_fitted_sigma(tmp_path: Path) -> None:
    plan = tmp_path / "plan.json"
    assert run_cli("plan", "--robot", "ur10", "--poses", 40, "--candidates", 300, "-o", plan)[0] == 0
    doc = json.loads(plan.read_text(encoding="utf-8"))
    for t in doc["targets"]:
        t["q"][5] = 0.4 + 0.002 * len(t["id"]) * (int(t["id"][1:]) % 7 - 3)
    plan.write_text(json.dumps(doc), encoding="utf-8")
    run, result = tmp_path / "run.json", tmp_path / "result.json"
    assert run_cli("simulate", "--plan", plan, "-o", run)[0] == 0
    code, _, stderr = run_cli("calibrate", run, "-o", result)
    # Poses this poor do not converge: the NO-GO names the poorly determined parameters as the cause.
    assert code == 3 and not result.exists()
    assert "NO-GO not-converged" in stderr and "warning: a5: σ " in stderr and "from the fit" in stderr
    code, _, stderr = run_cli("calibrate", run, "-o", result, "--accept-warnings")
    assert code == 0 and result.exists()
    assert "warning: a5: σ " in stderr and "from the fit" in stderr


def _write_setup(path: Path, setup: CellSetup) -> Path:
    save_document(path, setup_to_document(setup, robot_name=None))
    return path


def test_a_volume_whose_far_is_before_near_is_refused(tmp_path: Path) -> None:
    good = _write_setup(tmp_path / "good.json", CellSetup(np.eye(4), np.array([0.0, 0.0, 150.0])))
    data = json.loads(good.read_text(encoding="utf-8"))
    data["volume"]["far"] = 100.0  # below near = 150
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    before = tree(tmp_path)
    for args in (("plan", "-o", tmp_path / "p.json"), ("simulate", "-o", tmp_path / "r.json")):
        code, _, stderr = run_cli(*args, "--robot", "ur10", "--setup", bad)
        assert code == 2 and f"grindcell: error: {bad}: volume:" in stderr and "far" in stderr
    assert tree(tmp_path) == before
    code, _, stderr = run_cli(
        "setup", "new", "--robot", "ur10", "--near", 300, "--far", 200, "-o", tmp_path / "s.json"
    )
    assert code == 2 and "near/far: need 0 < near < far, got 300.0, 200.0" in stderr
    assert tree(tmp_path) == before


def test_a_scanner_looking_away_is_refused_quickly(tmp_path: Path) -> None:
    away = CellSetup(
        scanner_looking_at(np.array([1000.0, 0.0, 200.0]), np.array([3000.0, 0.0, 200.0])),
        np.array([12.0, -8.0, 150.0]),
    )
    path = _write_setup(tmp_path / "away.json", away)
    assert load_document(path, CellSetupDocument).robot_name is None
    before = tree(tmp_path)
    for args in (("plan", "-o", tmp_path / "p.json"), ("simulate", "-o", tmp_path / "r.json")):
        code, _, stderr = run_cli(*args, "--robot", "ur10", "--setup", path)
        assert (
            code == 2
            and "grindcell: error: set-up: 0 of" in stderr
            and "check the scanner pose T_S_B" in stderr
        )
    code, _, stderr = run_cli(
        "setup",
        "new",
        "--robot",
        "ur10",
        "--scanner-at",
        "1000,0,200",
        "--look-at",
        "3000,0,200",
        "-o",
        tmp_path / "s.json",
    )
    assert code == 2 and "reachable by ur10" in stderr
    assert tree(tmp_path) == before


def test_setup_new_keeps_the_seed_cells_obstacles_and_an_unknown_robot_is_named(tmp_path: Path) -> None:
    out = tmp_path / "seed.json"
    code, _, stderr = run_cli("setup", "new", "--robot", "abb-irb6650s", "-o", out)
    assert code == 0, stderr
    made, _ = load_setup(out)
    assert {b.name for b in made.obstacles} == {"scanner_housing", "floor", "belt_grinder"}
    code, _, stderr = run_cli("plan", "--robot", "kuka-kr16", "-o", tmp_path / "p.json")
    assert code == 2 and "robot: 'kuka-kr16' is neither a built-in model (abb-irb6650s, fanuc-m20ia" in stderr
