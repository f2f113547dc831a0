"""Blade files: mesh and path round trips, bad files named, path outputs written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d
import pytest

from libcal.blade import AVIATION_SPEC, NUCLEAR_SPEC, aviation_blade, raster_path
from libcal.path import default_belt_frame, nominal_blade_clamping, plan_joint_path, tool_in_base
from libcal.simulation import paper_cell
from services.io._errors import DocumentError
from services.io.blade_files import read_mesh, read_path, write_joint_path, write_mesh, write_path


@pytest.mark.parametrize("suffix", [".stl", ".ply", ".obj"])
def test_mesh_round_trip(tmp_path: Path, suffix: str) -> None:
    mesh = aviation_blade(n_span=12, n_chord=10).mesh
    write_mesh(tmp_path / f"blade{suffix}", mesh)
    back = read_mesh(tmp_path / f"blade{suffix}")
    assert len(back.faces) == len(mesh.faces)
    assert np.allclose(np.sort(back.vertices, axis=0), np.sort(mesh.vertices, axis=0), atol=1e-3)


def test_mesh_in_metres_is_refused_naming_the_file(tmp_path: Path) -> None:
    mesh = aviation_blade(n_span=12, n_chord=10).mesh
    m = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(mesh.vertices / 1000),
        o3d.utility.Vector3iVector(mesh.faces.astype(np.int32)),
    )
    o3d.io.write_triangle_mesh(tmp_path / "m.ply", m)
    with pytest.raises(DocumentError, match=r"m\.ply: vertices: .*factor of 1000"):
        read_mesh(tmp_path / "m.ply")
    (tmp_path / "empty.obj").write_text("# nothing\n")
    with pytest.raises(DocumentError, match="no triangles"):
        read_mesh(tmp_path / "empty.obj")
    with pytest.raises(DocumentError, match="unknown mesh format"):
        read_mesh(tmp_path / "m.step")


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_path_round_trip(tmp_path: Path, suffix: str) -> None:
    path = raster_path(AVIATION_SPEC, strips_per_side=2, spacing=20.0)
    write_path(tmp_path / f"p{suffix}", path)
    back = read_path(tmp_path / f"p{suffix}")
    assert np.allclose(back.T_W_P, path.T_W_P, atol=1e-6)
    assert np.array_equal(back.strip, path.strip) and np.array_equal(back.side, path.side)


def test_bad_path_file_is_named(tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text("x,y,z\n1,2,3\n")
    with pytest.raises(DocumentError, match=r"p\.csv: missing columns"):
        read_path(tmp_path / "p.csv")


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_joint_path_outputs(tmp_path: Path, suffix: str) -> None:
    true, nominal = paper_cell()
    path = raster_path(NUCLEAR_SPEC, strips_per_side=1, spacing=100.0)
    plan = plan_joint_path(
        true.robot,
        path,
        nominal_blade_clamping(),
        tool_in_base(default_belt_frame(), true),
        nominal=nominal.robot,
    )
    write_joint_path(tmp_path / f"grind{suffix}", path, plan)
    text = (tmp_path / f"grind{suffix}").read_text()
    assert len(text) > 100
    with pytest.raises(DocumentError, match=r"unknown output format '\.mod'; use \.json or \.csv"):
        write_joint_path(tmp_path / "grind.mod", path, plan)


def _figures() -> dict[str, object]:
    """A registration's figures as the bus contract has them (written here, not by the code)."""
    T = np.eye(4)
    T[2, 3] = 61.5
    return {
        "T_E_W": T.tolist(), "accepted": True, "message": "registered", "fitness": 0.84,
        "inlier_rmse": 0.03, "overlap": 0.77, "condition_number": 573.0, "covariance": None,
        "candidate_scores": [0.8], "n_points": 30000, "iterations": 5, "timings": {"total": 0.9},
    }  # fmt: skip


def test_registration_files_carry_a_schema_id_and_old_ones_still_read(tmp_path: Path) -> None:
    import json
    import re

    from schemas.blade import BladeRegistrationDocument
    from services.io.blade_files import read_registration, write_registration

    old = {
        "scan": "scan.npz", "model": "blade.stl", "calibration": "result.json",
        "calibration_sha256": "ab" * 32, "T_E_W_prior": None, "registration": _figures(),
    }  # fmt: skip
    legacy = tmp_path / "legacy.json"
    legacy.write_text(json.dumps(old), encoding="utf-8")
    doc = read_registration(legacy)  # written by grindcell register before the schema had an id
    assert doc.scan_frame == "scanner-robot" and doc.registration.T_E_W[2][3] == 61.5
    again = tmp_path / "again.json"
    write_registration(again, doc)
    data = json.loads(again.read_text(encoding="utf-8"))
    assert (
        data["schema_id"] == "grindcell.blade-registration/1" == BladeRegistrationDocument.schema_id_value()
    )
    assert read_registration(again) == doc

    cases = [
        (
            {**old, "schema_id": "grindcell.check-views/1"},
            "schema_id: this is a 'grindcell.check-views/1' document",
        ),
        ({"scan": "x"}, "schema_id: missing; expected 'grindcell.blade-registration/1'"),
        ({**old, "calibration": None}, "calibration, calibration_sha256: a scan mapped from {S} names"),
    ]
    for i, (content, problem) in enumerate(cases):
        bad = tmp_path / f"bad{i}.json"
        bad.write_text(json.dumps(content), encoding="utf-8")
        with pytest.raises(DocumentError, match=re.escape(problem)):
            read_registration(bad)


def _truth_fields() -> dict[str, object]:
    """A clamping truth as ``grindcell scan-blade`` wrote it before the schema had an id."""
    c, s = np.cos(0.03), np.sin(0.03)
    true = [[c, -s, 0.0, 1.5], [s, c, 0.0, -2.0], [0.0, 0.0, 1.0, 62.0], [0.0, 0.0, 0.0, 1.0]]
    nominal = np.eye(4)
    nominal[2, 3] = 60.0
    return {
        "blade": "nuclear-900", "seed": 3, "T_E_W_true": true, "T_E_W_nominal": nominal.tolist(),
        "check_views": None, "note": "simulation truth in the true cell's {E}",
    }  # fmt: skip


def test_clamping_truth_carries_a_schema_id_and_old_files_still_read(tmp_path: Path) -> None:
    import json
    import re

    from schemas import BladeClampingTruth
    from services.io.blade_files import clamping_truth_path, read_clamping_truth, write_clamping_truth

    assert clamping_truth_path(tmp_path / "scan.npz") == tmp_path / "scan.clamping.json"
    legacy = tmp_path / "legacy.clamping.json"
    legacy.write_text(json.dumps(_truth_fields()), encoding="utf-8")
    doc = read_clamping_truth(legacy)
    assert (doc.blade, doc.seed, doc.check_views) == ("nuclear-900", 3, None)
    assert doc.T_E_W_true[1][3] == -2.0 and doc.T_E_W_nominal[2][3] == 60.0
    again = tmp_path / "again.clamping.json"
    write_clamping_truth(again, doc)
    data = json.loads(again.read_text(encoding="utf-8"))
    assert data["schema_id"] == "grindcell.blade-clamping-truth/1" == BladeClampingTruth.schema_id_value()
    assert read_clamping_truth(again) == doc

    sheared = _truth_fields()
    sheared["T_E_W_true"] = [[1.0, 0.2, 0.0, 0.0], *np.eye(4)[1:].tolist()]
    renamed = {**_truth_fields(), "T_E_W_truth": np.eye(4).tolist()}
    other = {**_truth_fields(), "schema_id": "grindcell.check-views/1"}
    cases = [
        (other, "schema_id: this is a 'grindcell.check-views/1'"),
        ({"blade": "x"}, "schema_id: missing; expected 'grindcell.blade-clamping-truth/1'"),
        (sheared, "T_E_W_true: rotation block (rows 0–2, columns 0–2) is not a proper rotation matrix"),
        ({**_truth_fields(), "seed": -1}, "seed: Input should be greater than or equal to 0"),
        (renamed, "T_E_W_truth: Extra inputs are not permitted"),
    ]  # fmt: skip
    for i, (content, problem) in enumerate(cases):
        bad = tmp_path / f"bad{i}.json"
        bad.write_text(json.dumps(content), encoding="utf-8")
        with pytest.raises(DocumentError, match=re.escape(problem)):
            read_clamping_truth(bad)
