"""The lifecycle store: immutable versions, one active calibration, nothing lost to bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_helpers import RunFiles, run_cli, tree

from schemas import Activation, CalibrationResultDocument, ComparisonReport
from services.io import create_text, load_document, result_content_sha256
from services.store import DATA_DIR_ENV, CalibrationStore, data_dir


@pytest.fixture
def store(tmp_path: Path) -> Path:
    return tmp_path / "data"


def _rejected(run_files: RunFiles, out: Path) -> Path:
    """The result with a no-go verdict recorded."""
    code, _, _ = run_cli("verify", run_files.result, run_files.dataset, "--holdout-rms-max", 0.001, "-o", out)
    assert code == 1
    return out


def test_add_list_activate_active_in_order(run_files: RunFiles, store: Path) -> None:
    code, stdout, stderr = run_cli("store", "add", run_files.result, "--store", store, "--cell", "cell-7")
    assert code == 0, stderr
    assert stdout.startswith(f"stored {run_files.result} as cell cell-7 version 1 (")
    code, _, _ = run_cli("store", "add", run_files.verified, "--store", store)  # the only cell
    assert code == 0
    files = sorted((store / "cells/cell-7/calibrations").iterdir())
    assert [f.name[:5] for f in files] == ["0001-", "0002-"]
    second = load_document(files[1], CalibrationResultDocument)
    assert (second.cell_id, second.version) == ("cell-7", 2)
    assert files[1].name == f"0002-{result_content_sha256(second)[:12]}.json"

    code, stdout, _ = run_cli("store", "activate", 2, "--store", store)
    assert code == 0 and "active       cell cell-7 version 2 (previously none)" in stdout
    code, stdout, _ = run_cli("store", "active", "--store", store, "--path")
    assert code == 0 and stdout.strip() == str(files[1])
    code, stdout, _ = run_cli("store", "active", "--store", store, "--json")
    active = json.loads(stdout)
    assert code == 0 and (active["cell_id"], active["version"], active["file"]) == (
        "cell-7",
        2,
        str(files[1]),
    )
    assert active["sha256"] == result_content_sha256(second) == active["activation"]["sha256"]
    assert (active["activation"]["sequence"], active["activation"]["previous_version"]) == (1, None)
    code, stdout, _ = run_cli("store", "list", "--store", store, "--json")
    listed = json.loads(stdout)
    assert code == 0 and (listed["cell_id"], listed["active"]) == ("cell-7", 2)
    assert [(c["version"], c["accepted"]) for c in listed["calibrations"]] == [(1, None), (2, True)]
    assert [(a["sequence"], a["version"]) for a in listed["activations"]] == [(1, 2)]


def test_adding_the_same_file_twice_keeps_one_version(run_files: RunFiles, store: Path) -> None:
    assert run_cli("store", "add", run_files.verified, "--store", store)[0] == 0
    stored = next((store / "cells/default/calibrations").iterdir())
    before = tree(store)
    code, stdout, stderr = run_cli("store", "add", run_files.verified, "--store", store, "--json")
    assert code == 0 and "already stored as cell default version 1; nothing written" in stderr
    added = json.loads(stdout)
    assert not added["created"] and (added["cell_id"], added["version"], added["file"]) == (
        "default", 1, str(stored)
    )  # fmt: skip
    # The stored copy (with cell_id and version set) is the same calibration, too.
    code, _, stderr = run_cli("store", "add", stored, "--store", store)
    assert code == 0 and "already stored" in stderr
    assert tree(store) == before


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["parameters"][0].update(delta="x"),
            "parameters[0].delta: Input should be a valid number",
        ),
        (lambda d: d.pop("calibrated"), "calibrated: Field required"),
        (lambda d: d.update(schema_id="grindcell.calibration-dataset/1"), "schema_id: this is a"),
        (lambda d: d.update(cell_id="../evil"), "cell_id: String should match pattern"),
    ],
)
def test_a_corrupt_file_is_refused_and_the_store_is_intact(
    run_files: RunFiles, store: Path, tmp_path: Path, edit, message: str
) -> None:
    assert run_cli("store", "add", run_files.verified, "--store", store)[0] == 0
    before = tree(store)
    data = json.loads(run_files.result.read_text(encoding="utf-8"))
    edit(data)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    code, stdout, stderr = run_cli("store", "add", bad, "--store", store)
    assert code == 2 and stdout == ""
    assert stderr.startswith(f"grindcell: error: {bad}: ") and message in stderr
    assert stderr.count("\n") == 1
    assert tree(store) == before


def test_truncated_json_and_a_bad_cell_id_are_refused(
    run_files: RunFiles, store: Path, tmp_path: Path
) -> None:
    bad = tmp_path / "cut.json"
    bad.write_text(run_files.result.read_text(encoding="utf-8")[:500], encoding="utf-8")
    code, _, stderr = run_cli("store", "add", bad, "--store", store)
    assert code == 2 and "not valid JSON at line" in stderr
    code, _, stderr = run_cli("store", "add", run_files.result, "--store", store, "--cell", "a/b")
    assert code == 2 and "cell: 'a/b' is not a cell id" in stderr
    assert not store.exists()


def test_a_result_of_another_cell_or_robot_is_refused(
    run_files: RunFiles, store: Path, tmp_path: Path
) -> None:
    assert run_cli("store", "add", run_files.verified, "--store", store, "--cell", "c1")[0] == 0
    stored = next((store / "cells/c1/calibrations").iterdir())
    code, _, stderr = run_cli("store", "add", stored, "--store", store, "--cell", "c2")
    assert code == 2 and "cell_id: the result belongs to cell 'c1', not 'c2'" in stderr
    data = json.loads(run_files.result.read_text(encoding="utf-8"))
    data["prior"]["robot"]["name"] = "ur10"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(data), encoding="utf-8")
    before = tree(store)
    code, _, stderr = run_cli("store", "add", other, "--store", store, "--cell", "c1")
    assert code == 2 and "prior.robot.name: the result is for 'ur10'" in stderr
    assert tree(store) == before


def test_activate_needs_an_accepted_verdict_unless_forced(
    run_files: RunFiles, store: Path, tmp_path: Path
) -> None:
    rejected = _rejected(run_files, tmp_path / "rejected.json")
    for f in (run_files.result, rejected, run_files.verified):
        assert run_cli("store", "add", f, "--store", store)[0] == 0
    code, _, stderr = run_cli("store", "activate", 1, "--store", store)
    assert code == 2 and "version 1: it has no acceptance verdict" in stderr
    code, _, stderr = run_cli("store", "activate", 2, "--store", store)
    assert code == 2 and "version 2: its verdict is no-go (failed: holdout_rms); --force" in stderr
    assert not (store / "cells/default/active.json").exists()
    code, _, _ = run_cli("store", "active", "--store", store)
    assert code == 1

    assert run_cli("store", "activate", 3, "--store", store)[0] == 0
    code, stdout, stderr = run_cli("store", "activate", 2, "--store", store, "--force", "--json")
    assert code == 0 and "activated by --force" in stderr
    done = json.loads(stdout)
    assert done["changed"] and (done["activation"]["version"], done["activation"]["forced"]) == (2, True)
    active = load_document(store / "cells/default/active.json", Activation)
    assert (active.version, active.forced, active.accepted, active.previous_version) == (2, True, False, 3)
    records = CalibrationStore(store).activations("default")
    assert [(a.sequence, a.version, a.forced) for a in records] == [(1, 3, False), (2, 2, True)]
    code, stdout, stderr = run_cli("store", "activate", 2, "--store", store, "--force", "--json")
    assert code == 0 and "already active; nothing written" in stderr
    again = json.loads(stdout)
    assert not again["changed"] and again["activation"]["sequence"] == 2
    code, _, stderr = run_cli("store", "activate", 9, "--store", store)
    assert code == 2 and "version: cell 'default' has no version 9 (stored: [1, 2, 3])" in stderr


def test_a_stored_file_changed_afterwards_is_detected(run_files: RunFiles, store: Path) -> None:
    assert run_cli("store", "add", run_files.verified, "--store", store)[0] == 0
    path = next((store / "cells/default/calibrations").iterdir())
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace('"residual_rms": 0.', '"residual_rms": 1.', 1), encoding="utf-8")
    code, stdout, stderr = run_cli("store", "list", "--store", store, "--json")
    (entry,) = json.loads(stdout)["calibrations"]
    assert code == 0 and entry["sha256"] is None and "changed after it was added" in entry["problem"]
    code, _, stderr = run_cli("store", "activate", 1, "--store", store)
    assert code == 2 and "changed after it was added" in stderr
    assert not (store / "cells/default/active.json").exists()


def test_compare_two_stored_versions(run_files: RunFiles, store: Path, tmp_path: Path) -> None:
    # The one-step paper fit is a NO-GO of its own (χ² far above the noise): written on request.
    code, _, stderr = run_cli(
        "calibrate", run_files.dataset, "-o", tmp_path / "p.json", "--method", "paper", "--accept-warnings"
    )
    assert code == 0, stderr
    for f in (run_files.result, tmp_path / "p.json"):
        assert run_cli("store", "add", f, "--store", store)[0] == 0
    code, stdout, stderr = run_cli("store", "compare", 1, 2, "--store", store, "--poses", 30)
    assert code == 0, stderr
    assert stdout.startswith("cell default: version 2 against version 1")
    assert "predicted centre differences over 30 physical poses" in stdout
    code, stdout, _ = run_cli("store", "compare", 1, 2, "--store", store, "--poses", 30, "--json")
    report = ComparisonReport.model_validate(json.loads(stdout))
    assert (report.a.version, report.b.version) == (1, 2)
    assert report.predictions.n == 30 and report.predictions.rms > 0
    assert len(report.parameters) == 34  # 24 DH, β2, 6 + 3
    code, _, stderr = run_cli("store", "compare", 1, 5, "--store", store)
    assert code == 2 and "no version 5" in stderr


def test_the_data_directory_comes_from_the_environment(
    run_files: RunFiles, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(DATA_DIR_ENV, str(tmp_path / "env-store"))
    assert data_dir() == tmp_path / "env-store" and data_dir(tmp_path) == tmp_path
    assert run_cli("store", "add", run_files.result)[0] == 0
    assert (tmp_path / "env-store/cells/default/calibrations").is_dir()
    monkeypatch.delenv(DATA_DIR_ENV)
    assert data_dir() == Path("grindcell-data")


def test_several_cells_need_a_name(run_files: RunFiles, store: Path) -> None:
    for cell in ("a", "b"):
        assert run_cli("store", "add", run_files.result, "--store", store, "--cell", cell)[0] == 0
    code, _, stderr = run_cli("store", "list", "--store", store)
    assert code == 2 and "holds cells a, b; name one with --cell" in stderr
    code, _, stderr = run_cli("store", "list", "--store", store / "empty")
    assert code == 2 and "holds no calibrations yet" in stderr


def test_create_text_never_replaces_a_file(tmp_path: Path) -> None:
    path = tmp_path / "f.json"
    create_text(path, "first\n")
    with pytest.raises(FileExistsError):
        create_text(path, "second\n")
    assert path.read_text(encoding="utf-8") == "first\n"
    assert [p.name for p in tmp_path.iterdir()] == ["f.json"]  # no temporary left behind


def test_loading_a_missing_version_names_it(store: Path) -> None:
    with pytest.raises(ValueError, match="has no version 1"):
        CalibrationStore(store).load("default", 1)
    assert CalibrationStore(store).cells() == []
