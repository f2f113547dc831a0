"""Raw scans end to end: simulate --clouds → calibrate (bad scans rejected with reasons) → evaluate
(the paper's Section IV-A figures) → verify (the paper's checks)."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_helpers import run_cli

from services.io import DocumentError, load_scan_dataset, read_cloud, read_json, write_cloud

#: What each injected kind of bad scan is rejected for.
REASONS = {
    "empty": "empty: the PLY file holds no points",
    "planar": "coplanar",
    "nan": "is not finite (NaN or inf)",
    "wrong-size": "diameter off nominal by +11.",
}


@dataclass(frozen=True)
class ScanRun:
    """A simulated raw-scan run (30 poses, 4 bad scans, 6 held out) and its calibration."""

    dataset: Path
    holdout: Path
    truth: Path
    result: Path
    summary: dict[str, Any]


@pytest.fixture(scope="module")
def scan_run(tmp_path_factory: pytest.TempPathFactory) -> ScanRun:
    d = tmp_path_factory.mktemp("scans")
    dataset = d / "run.json"
    code, _, err = run_cli(
        "simulate", "-o", dataset, "--poses", 30, "--holdout", 6, "--seed", 3,
        "--clouds", "--pitch-scale", 5, "--bad-scans", 4,
    )  # fmt: skip
    assert code == 0, err
    code, out, err = run_cli("calibrate", dataset, "-o", d / "result.json", "--json")
    assert code == 0, err
    summary = json.loads(out)
    return ScanRun(dataset, d / "run.holdout.json", d / "run.truth.json", d / "result.json", summary)


def test_simulate_writes_one_cloud_per_pose_beside_the_dataset(scan_run: ScanRun) -> None:
    doc = read_json(scan_run.dataset)
    obs = doc["observations"]
    assert len(obs) == 30 and all("centre_S" not in o for o in obs)
    assert [o["cloud"] for o in obs[:2]] == ["run.clouds/p000.ply", "run.clouds/p001.ply"]
    assert sorted(doc["metadata"]["bad_scans"].values()) == ["empty", "nan", "planar", "wrong-size"]
    good = next(o for o in obs if o["id"] not in doc["metadata"]["bad_scans"])
    assert read_cloud(scan_run.dataset.parent / good["cloud"]).shape[0] > 1000
    held, _ = load_scan_dataset(scan_run.holdout)
    assert len(held.ids) == 6 and not held.unreadable


def test_bad_scans_are_rejected_with_reasons_and_the_rest_calibrates(scan_run: ScanRun) -> None:
    bad = read_json(scan_run.dataset)["metadata"]["bad_scans"]
    result = read_json(scan_run.result)
    record = result["scans"]
    assert record["approach"] == "two-stage" and record["scans"] == 30
    rejected = {r["id"]: r for r in record["rejected"]}
    assert set(rejected) == set(bad)
    for name, kind in bad.items():
        assert REASONS[kind] in rejected[name]["reason"], rejected[name]
    assert len(result["residuals"]) == 26 and not {r["id"] for r in result["residuals"]} & set(bad)
    assert result["method"] == "identified" and result["converged"]
    shown = scan_run.summary["scans"]  # what the command said is what the result records
    assert (shown["used"], shown["scans"], shown["approach"]) == (26, 30, "two-stage")
    assert shown["rejected"] == record["rejected"] and scan_run.summary["poses"] == 26
    assert {r["cloud"] for r in shown["rejected"]} == {f"run.clouds/{name}.ply" for name in bad}


def test_inf_and_too_small_clouds_and_the_direct_approach(scan_run: ScanRun, tmp_path: Path) -> None:
    shutil.copytree(scan_run.dataset.parent / "run.clouds", tmp_path / "run.clouds")
    dataset = tmp_path / "run.json"
    shutil.copy(scan_run.dataset, dataset)
    cloud = read_cloud(tmp_path / "run.clouds/p000.ply")
    inf = cloud.copy()
    inf[3, 0] = np.inf
    write_cloud(tmp_path / "run.clouds/p000.ply", inf)
    write_cloud(tmp_path / "run.clouds/p001.ply", cloud[:40])
    code, out, err = run_cli("calibrate", dataset, "-o", tmp_path / "r.json", "--approach", "direct")
    assert code == 0, err
    record = read_json(tmp_path / "r.json")["scans"]
    reasons = {r["id"]: r["reason"] for r in record["rejected"]}
    assert reasons["p000"].startswith("point 3: [inf, ") and "not finite" in reasons["p000"]
    assert reasons["p001"].startswith("too few points on the sphere: ") and " < 500" in reasons["p001"]
    assert record["approach"] == "direct" and len(reasons) == 6
    assert "scans        24 of 30 used (direct), 6 rejected" in out  # the scans line a person reads


def test_evaluate_shows_the_papers_figures_before_and_after(scan_run: ScanRun) -> None:
    code, out, err = run_cli("evaluate", scan_run.result, scan_run.holdout, "--truth", scan_run.truth)
    assert code == 0, err
    assert "vs true centres" in out and "Section IV-A, mm" in out and "after: calibrated" in out
    code, out, err = run_cli(
        "evaluate", scan_run.result, scan_run.holdout, "--truth", scan_run.truth, "--json"
    )
    assert code == 0, err
    held = json.loads(out)
    assert held["reference"] == "true" and held["calibrated"]["n"] == 6
    paper = {r["label"]: (r["paper_e"], r["paper_std"]) for r in held["paper_iv_a"]}
    assert paper["before: the result's prior"] == (0.1493, 0.0789)
    assert paper["after: calibrated"] == (0.0466, 0.0254)
    # Six held-out scans are too few to fit T_S_B and c_E alone: that row is left out, with a note.
    assert not any(label.startswith("hand-eye only") for label in paper)
    assert "too few scans to fit T_S_B and c_E alone" in err
    code, out, err = run_cli("evaluate", scan_run.result, scan_run.dataset, "--json")
    assert code == 0, err
    rows = {r["label"]: r for r in json.loads(out)["paper_iv_a"]}
    before, hand_eye = rows["before: the result's prior"], rows["hand-eye only: nominal DH"]
    after = rows["after: calibrated"]
    assert after["e_std"] < 0.1 < hand_eye["e_std"] <= before["e_std"] * 1.5
    assert after["e"] < 0.05 and after["n_scans"] == 26
    assert (after["paper_e"], after["paper_std"]) == (0.0466, 0.0254)
    assert (before["paper_e"], before["paper_std"]) == (0.1493, 0.0789)


def test_verify_judges_the_papers_e_and_e_std(scan_run: ScanRun) -> None:
    code, out, err = run_cli("verify", scan_run.result, scan_run.dataset, "--json")
    assert code in (0, 1), err
    checks = {c["name"]: c for c in json.loads(out)["acceptance"]["checks"]}
    assert {"paper_e", "paper_std", "holdout_rms"} <= set(checks)
    assert checks["paper_e"]["value"] < checks["paper_e"]["limit"]
    assert "rejected scan p" in err


def _edited_dataset(scan_run: ScanRun, tmp_path: Path, index: int, **fields: object) -> Path:
    doc = read_json(scan_run.dataset)
    doc["observations"][index].update(fields)
    doc["observations"][index] = {k: v for k, v in doc["observations"][index].items() if v is not None}
    path = tmp_path / "run.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    shutil.copytree(scan_run.dataset.parent / "run.clouds", tmp_path / "run.clouds")
    return path


def test_a_mix_of_clouds_and_centres_is_refused(scan_run: ScanRun, tmp_path: Path) -> None:
    path = _edited_dataset(scan_run, tmp_path, 5, cloud=None, centre_S=[0.0, 0.0, 500.0])
    code, _, err = run_cli("calibrate", path, "-o", tmp_path / "r.json")
    assert code == 2
    assert f"{path}: observations[5].cloud: missing, while observations[0] references a cloud" in err
    assert not (tmp_path / "r.json").exists()


def test_a_missing_cloud_file_is_a_dataset_error(scan_run: ScanRun, tmp_path: Path) -> None:
    path = _edited_dataset(scan_run, tmp_path, 2, cloud="run.clouds/gone.ply")
    code, _, err = run_cli("calibrate", path, "-o", tmp_path / "r.json")
    assert code == 2
    assert f"{tmp_path / 'run.clouds/gone.ply'}: no such file (observations[2].cloud" in err
    with pytest.raises(DocumentError, match="no such file"):
        load_scan_dataset(path)


def test_raw_scans_take_identified_only(scan_run: ScanRun, tmp_path: Path) -> None:
    code, _, err = run_cli("calibrate", scan_run.dataset, "-o", tmp_path / "r.json", "--method", "paper")
    assert code == 2 and "raw scans are calibrated with identified only" in err


def test_a_dataset_of_centres_is_not_a_scan_dataset(run_files, tmp_path: Path) -> None:
    with pytest.raises(DocumentError, match="no cloud files; this is a dataset of centres"):
        load_scan_dataset(run_files.dataset)


def test_simulate_writes_other_cloud_formats(tmp_path: Path) -> None:
    code, out, err = run_cli(
        "simulate", "-o", tmp_path / "s.json", "--poses", 12, "--clouds", "--pitch-scale", 8,
        "--cloud-format", "xyz",
    )  # fmt: skip
    assert code == 0, err
    data, _ = load_scan_dataset(tmp_path / "s.json")
    assert data.cloud_files[0] == "s.clouds/p000.xyz" and not data.unreadable
    assert all(len(c) > 100 for c in data.clouds) and "wrote" in out


def test_clouds_read_from_e57_calibrate_as_from_ply(tmp_path: Path) -> None:
    """The same simulated scans written as E57 and as PLY give the same calibration."""
    results = {}
    for fmt in ("ply", "e57"):
        dataset = tmp_path / fmt / "run.json"
        code, _, err = run_cli(
            "simulate", "-o", dataset, "--poses", 24, "--seed", 5, "--clouds", "--pitch-scale", 5,
            "--cloud-format", fmt,
        )  # fmt: skip
        assert code == 0, err
        code, _, err = run_cli("calibrate", dataset, "-o", tmp_path / fmt / "result.json")
        assert code == 0, err
        results[fmt] = read_json(tmp_path / fmt / "result.json")
    ply, e57 = results["ply"], results["e57"]
    assert read_json(tmp_path / "e57" / "run.json")["observations"][0]["cloud"] == "run.clouds/p000.e57"
    values = {r: np.array([p["delta"] for p in results[r]["parameters"]]) for r in results}
    # E57 holds float32 about each cloud's centroid (~1e-5 mm): the fits agree far below their σ
    np.testing.assert_allclose(values["e57"], values["ply"], atol=1e-4)
    assert abs(e57["residual_rms"] - ply["residual_rms"]) < 1e-4
    assert len(e57["residuals"]) == len(ply["residuals"])


def test_a_declared_scanner_noise_weights_the_fits_and_bad_declarations_are_refused(
    scan_run: ScanRun, tmp_path: Path
) -> None:
    """--scanner-noise: the same scans accepted and rejected, a result within its σ of the
    unweighted one; malformed or impossible models, and centre datasets, refused by name."""
    out = tmp_path / "weighted.json"
    code, stdout, err = run_cli(
        "calibrate", scan_run.dataset, "-o", out, "--scanner-noise", "0.007,0.040,0.0202,0.0433", "--json"
    )
    assert code == 0, err
    assert json.loads(stdout)["scans"]["used"] == 26
    weighted, plain = read_json(out), read_json(scan_run.result)
    assert {r["id"] for r in weighted["scans"]["rejected"]} == {r["id"] for r in plain["scans"]["rejected"]}
    w = {p["name"]: p for p in weighted["parameters"]}
    for p in plain["parameters"]:
        if p["std"] is not None:
            assert abs(w[p["name"]]["delta"] - p["delta"]) <= 3.0 * p["std"], p["name"]
    for text, message in (
        ("0.01,0.02", "--scanner-noise: expected 4 or 6 comma-separated numbers"),
        ("a,b,c,d", "--scanner-noise: expected 4 or 6 comma-separated numbers"),
        ("-0.01,0.02,0.01,0.01", "--scanner-noise: sigma_ray: expected two finite mm values >= 0"),
        ("0.01,0.02,0.01,0.01,300,200", "--scanner-noise: depth: expected near < far"),
    ):
        code, _, err = run_cli(
            "calibrate", scan_run.dataset, "-o", tmp_path / "x.json", "--scanner-noise", text
        )
        assert code == 2 and message in err, err
        assert not (tmp_path / "x.json").exists()
