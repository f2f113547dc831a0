"""``grindcell blade``, ``scan-blade``, ``register``, ``check-views`` and ``path`` end to end on files.

The blade is meshed coarsely and scanned with a small ray grid so the module runs in seconds;
the calibration is the run's result with its calibrated cell replaced by the simulated truth, so
the registered clamping can be compared with the true one (a calibration from sphere centres fixes
{E} only up to its gauge) and the planned joints can be run on the true robot. The check views
are tried on the truth with three joint offsets put off by 0.1–0.2 mrad: an error that varies with
the pose, which the check views are for.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from cli_helpers import RunFiles, run_cli
from program_readers import read_krl, read_program_csv, read_rapid

from libcal import CellModel
from libcal.kinematics import forward_kinematics
from libcal.path import default_belt_frame
from libcal.simulation import clamping_error
from schemas.calibration import CalibrationResultDocument
from services.io import (
    cell_to_spec,
    load_document,
    load_result,
    result_content_sha256,
    result_with,
    save_document,
)
from services.io.blade_files import (
    clamping_truth_path,
    read_clamping_truth,
    read_mesh,
    read_path,
    read_registration,
)
from services.workflows import SimulatedRun

MESH = ("--n-span", "60", "--n-chord", "40")
RAYS = ("--rays-x", "200", "--rays-y", "120")
SAMPLING = ("--model-spacing", "1.5")


@dataclass(frozen=True)
class BladeFiles:
    """The nuclear blade and its path, a scan of it, the truth-calibrated result and its registration."""

    blade_dir: Path
    scan: Path
    calibration: Path
    registration: Path

    @property
    def mesh(self) -> Path:
        return self.blade_dir / "blade.stl"


@pytest.fixture(scope="module")
def files(
    tmp_path_factory: pytest.TempPathFactory, run_files: RunFiles, small_run: SimulatedRun
) -> BladeFiles:
    d = tmp_path_factory.mktemp("blade")
    out = BladeFiles(d / "nuclear", d / "scan.npz", d / "perfect.json", d / "registration.json")
    code, _, stderr = run_cli("blade", out.blade_dir, *MESH, "--strips-per-side", 2, "--spacing", 40)
    assert code == 0, stderr
    code, _, stderr = run_cli("scan-blade", out.scan, "--model", out.mesh, "--seed", 4, *RAYS)
    assert code == 0, stderr
    doc = load_document(run_files.result, CalibrationResultDocument)
    save_document(out.calibration, result_with(doc, calibrated=cell_to_spec(small_run.true)))
    code, stdout, stderr = run_cli(
        "register", out.scan, "--model", out.mesh, "--calibration", out.calibration,
        "--out", out.registration, *SAMPLING, "--json",
    )  # fmt: skip
    assert code == 0, stderr
    figures = json.loads(stdout)["registration"]
    assert figures["accepted"] and figures["message"].startswith("registered: fitness")
    return out


def test_blade_writes_a_mesh_and_a_path_that_read_back(files: BladeFiles, tmp_path: Path) -> None:
    mesh = read_mesh(files.mesh)
    path_json, path_csv = read_path(files.blade_dir / "path.json"), read_path(files.blade_dir / "path.csv")
    assert len(path_json) == len(path_csv) and set(path_json.strip.tolist()) == {0, 1, 2, 3}
    np.testing.assert_allclose(path_json.T_W_P, path_csv.T_W_P, atol=1e-6)
    assert mesh.vertices[:, 2].min() >= 0.0 and mesh.vertices[:, 2].max() == pytest.approx(900.0)

    code, stdout, stderr = run_cli(
        "blade", tmp_path, "--kind", "aviation", "--mesh-format", "obj", *MESH, "--json"
    )
    assert code == 0, stderr
    out = json.loads(stdout)
    assert out["blade"] == "aviation-320" and out["length_mm"] == 320.0 and out["strips"] == 16
    assert len(read_mesh(tmp_path / "blade.obj").faces) == out["faces"]
    assert len(read_path(tmp_path / "path.csv")) == out["waypoints"]
    assert "[1/2] generating the aviation blade" in stderr


def test_scan_register_path_round_trip(files: BladeFiles, small_run: SimulatedRun, tmp_path: Path) -> None:
    T_true = np.array(read_clamping_truth(clamping_truth_path(files.scan)).T_E_W_true)
    record = read_registration(files.registration)
    assert record.registration.accepted and record.registration.covariance is not None
    assert record.scan == str(files.scan) and record.T_E_W_prior is None
    dt, dr = clamping_error(np.array(record.registration.T_E_W), T_true)
    assert dt < 0.05 and dr < 1e-4

    code, stdout, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", files.registration,
        "--calibration", files.calibration, "--out-dir", tmp_path, "--rapid", "--rapid-mode", "joints",
        "--json",
    )  # fmt: skip
    assert code == 0, stderr
    planned = json.loads(stdout)
    assert planned["feasible"] and planned["problems"] == [] and planned["branch"] is not None
    assert planned["executable"] == planned["waypoints"] and planned["max_position_error_mm"] < 1e-3
    joints = json.loads((tmp_path / "joints.json").read_text(encoding="utf-8"))
    assert joints["feasible"] and all(w["ok"] for w in joints["waypoints"])
    rows = list(csv.DictReader((tmp_path / "joints.csv").open(encoding="utf-8")))
    assert len(rows) == len(joints["waypoints"])
    rapid = read_rapid((tmp_path / "GrindPath.mod").read_text(encoding="utf-8"))
    assert rapid.q is not None and rapid.kind.count("contact") == len(rows)
    # Run the joint targets on the true robot holding the truly clamped blade: every contact
    # point of the path lands on the belt's contact point (the origin of {T}).
    path = read_path(files.blade_dir / "path.json")
    q = np.array([w["q_rad"] for w in joints["waypoints"]])
    true = small_run.true
    T_T_P = default_belt_frame() @ true.T_S_B @ forward_kinematics(true.robot, q) @ T_true @ path.T_W_P
    assert np.linalg.norm(T_T_P[:, :3, 3], axis=1).max() < 0.05


def test_calibration_to_rapid_and_krl_programs_of_the_same_path(
    files: BladeFiles, small_run: SimulatedRun, tmp_path: Path
) -> None:
    """calibration → registration → path → a RAPID, a KRL and a CSV program, read back by their
    own parsers: the same targets to 1e-6 mm / 1e-6°, the calibration's digest in each header,
    and the re-read joints put the blade on the belt at contact and 30 mm above it off contact."""
    code, stdout, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", files.registration,
        "--calibration", files.calibration, "--out-dir", tmp_path,
        "--program", "rapid", "--program", "krl", "--program", "csv", "--json",
    )  # fmt: skip
    assert code == 0, stderr
    written = {Path(f).name for f in json.loads(stdout)["files"]}
    assert {"GrindPath.mod", "GrindPath.src", "GrindPath.dat", "GrindPath.csv"} <= written
    text = {
        s: (tmp_path / f"GrindPath.{s}").read_text(encoding="utf-8") for s in ("mod", "src", "dat", "csv")
    }
    rapid, krl = read_rapid(text["mod"]), read_krl(text["src"], text["dat"])
    table = read_program_csv(text["csv"])
    assert rapid.T_B_E is not None and krl.T_B_E is not None and krl.q is not None and table.q is not None
    assert (
        rapid.kind == krl.kind == table.kind and rapid.kind[0] == "approach" and rapid.kind[-1] == "retract"
    )
    for other in (krl.T_B_E, table.T_B_E):
        assert np.abs(rapid.T_B_E[:, :3, 3] - other[:, :3, 3]).max() < 1e-6
        frob = np.linalg.norm(rapid.T_B_E[:, :3, :3] - other[:, :3, :3], axis=(1, 2))
        assert np.rad2deg(2 * np.arcsin(frob / (2 * np.sqrt(2)))).max() < 1e-6
    assert np.rad2deg(np.abs(krl.q - table.q)).max() < 1e-6
    np.testing.assert_allclose(rapid.speed, krl.speed, rtol=1e-9)
    doc = load_document(files.calibration, CalibrationResultDocument)
    digest = result_content_sha256(doc)
    assert rapid.header["calibration sha256"] == krl.header["calibration sha256"] == digest
    assert table.header["calibration sha256"] == digest
    # The controller runs the nominal model: its Cartesian targets are the prior's pose of the joints.
    prior = load_result(files.calibration)[0].prior
    np.testing.assert_allclose(forward_kinematics(prior.robot, krl.q), krl.T_B_E, atol=1e-6)
    # On the (here: true) calibrated robot the contact targets touch the belt, the others are above it.
    truth = read_clamping_truth(clamping_truth_path(files.scan))
    path = read_path(files.blade_dir / "path.json")
    waypoint = np.array([int(w) for w in read_csv_column(text["csv"], "waypoint")])
    true = small_run.true
    T_T_P = (
        default_belt_frame() @ true.T_S_B @ forward_kinematics(true.robot, krl.q)
        @ np.array(truth.T_E_W_true) @ path.T_W_P[waypoint]
    )  # fmt: skip
    contact = np.array([k == "contact" for k in krl.kind])
    assert np.linalg.norm(T_T_P[contact, :3, 3], axis=1).max() < 0.05
    assert np.abs(T_T_P[~contact, 2, 3] - 30.0).max() < 0.05


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--program", "abb"), "--program: unknown format 'abb'; use rapid, krl, csv"),
        (("--program", "krl", "--clearance", "0"), "--clearance: must be positive, got 0"),
        (("--program", "krl", "--air-speed", "-5"), "--air-speed: must be positive, got -5"),
    ],
)
def test_bad_program_options_exit_2_and_write_nothing(
    files: BladeFiles, tmp_path: Path, args: tuple[str, ...], message: str
) -> None:
    code, _, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", files.registration,
        "--calibration", files.calibration, "--out-dir", tmp_path / "out", *args,
    )  # fmt: skip
    assert code == 2 and message in stderr
    assert not (tmp_path / "out").exists()


def test_a_clearance_out_of_reach_is_refused_naming_the_strip(files: BladeFiles, tmp_path: Path) -> None:
    code, _, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", files.registration,
        "--calibration", files.calibration, "--out-dir", tmp_path / "out", "--program", "rapid",
        "--clearance", "3000",
    )  # fmt: skip
    assert (
        code == 1 and "no robot program written: clearance: the approach of strip 0 is out of reach" in stderr
    )
    assert not (tmp_path / "out").exists()


def read_csv_column(text: str, column: str) -> list[str]:
    rows = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    return [r[column] for r in rows]


def test_a_registration_holds_on_its_own_calibration_only(files: BladeFiles, run_files: RunFiles) -> None:
    code, _, stderr = run_cli(
        "path", files.blade_dir / "path.csv", "--registration", files.registration,
        "--calibration", run_files.result, "--out-dir", files.blade_dir / "other",
    )  # fmt: skip
    assert code == 2 and f"{files.registration}: calibration_sha256" in stderr
    assert not (files.blade_dir / "other").exists()


def test_unreachable_waypoints_are_reported_not_clipped(files: BladeFiles, tmp_path: Path) -> None:
    far = default_belt_frame()
    far[2, 3] -= 1500.0  # the belt 1.5 m further from the scanner: out of reach with this blade
    belt = tmp_path / "belt.json"
    belt.write_text(json.dumps({"T_T_S": far.tolist()}), encoding="utf-8")
    code, stdout, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", files.registration,
        "--calibration", files.calibration, "--belt", belt, "--out-dir", tmp_path, "--rapid",
        "--program", "krl", "--json",
    )  # fmt: skip
    planned = json.loads(stdout)
    assert code == 1 and not planned["feasible"] and planned["problems"][0]["kind"] == "unreachable"
    assert "waypoint 0 (strip 0): unreachable: no solution" in stderr
    assert "no robot program written" in stderr and "GrindPath.src" in stderr
    assert not any((tmp_path / f"GrindPath.{s}").exists() for s in ("mod", "src", "dat"))
    joints = json.loads((tmp_path / "joints.json").read_text(encoding="utf-8"))
    assert not joints["feasible"] and not joints["waypoints"][0]["ok"]


def test_a_scan_of_the_wrong_blade_is_refused(files: BladeFiles, tmp_path: Path) -> None:
    code, _, stderr = run_cli("blade", tmp_path / "aviation", "--kind", "aviation", *MESH)
    assert code == 0, stderr
    out = tmp_path / "wrong.json"
    code, stdout, stderr = run_cli(
        "register", files.scan, "--model", tmp_path / "aviation" / "blade.stl",
        "--calibration", files.calibration, "--out", out, *SAMPLING,
    )  # fmt: skip
    assert code == 1 and stdout.startswith("registration REFUSED")
    assert "registration refused: fitness" in stderr
    assert not read_registration(out).registration.accepted  # the refusal is on record
    code, _, stderr = run_cli(
        "path", tmp_path / "aviation" / "path.json", "--registration", out, "--calibration", files.calibration
    )
    assert code == 2 and f"{out}: registration.accepted: false" in stderr


def _write_mesh(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(vertices), o3d.utility.Vector3iVector(faces.astype(np.int32))
    )
    assert o3d.io.write_triangle_mesh(path, mesh)


def test_bad_mesh_files_exit_2_naming_the_file(files: BladeFiles, tmp_path: Path) -> None:
    good = read_mesh(files.mesh)
    metres, empty = tmp_path / "metres.ply", tmp_path / "empty.obj"
    _write_mesh(metres, good.vertices / 1000.0, good.faces)
    empty.write_text("# no geometry\n", encoding="utf-8")
    cases = [
        (metres, "factor of 1000"),
        (empty, "no triangles"),
        (tmp_path / "blade.step", "unknown mesh format"),
    ]
    for mesh, problem in cases:
        out = tmp_path / "reg.json"
        code, _, stderr = run_cli(
            "register", files.scan, "--model", mesh, "--calibration", files.calibration, "--out", out
        )
        assert code == 2, stderr
        assert stderr.startswith(f"grindcell: error: {mesh}: ") and problem in stderr
        assert not out.exists()


def test_bad_scan_files_exit_2_naming_the_file_and_array(files: BladeFiles, tmp_path: Path) -> None:
    with np.load(files.scan) as npz:
        arrays = {k: npz[k] for k in npz.files}
    bad_index = {**arrays, "pose_index": arrays["pose_index"] + 10}
    five_joints = {**arrays, "q": arrays["q"][:, :5]}
    no_q = {k: v for k, v in arrays.items() if k != "q"}
    cases = [
        (bad_index, "pose_index: entries must lie in [0, 3]"),
        (five_joints, "q: 5 readings per pose; the robot of"),
        (no_q, "missing arrays ['q']"),
    ]
    for i, (content, problem) in enumerate(cases):
        scan = tmp_path / f"scan{i}.npz"
        np.savez(scan, **content)
        code, _, stderr = run_cli("register", scan, "--model", files.mesh, "--calibration", files.calibration)
        assert code == 2 and stderr.startswith(f"grindcell: error: {scan}: ") and problem in stderr, stderr
    text = tmp_path / "scan.npz"
    text.write_text("not an archive", encoding="utf-8")
    code, _, stderr = run_cli("register", text, "--model", files.mesh, "--calibration", files.calibration)
    assert code == 2 and f"{text}: not a NumPy .npz archive" in stderr


@dataclass(frozen=True)
class CheckFiles:
    """On a calibration off the truth: its registration, check views, and the scan taken at them."""

    calibration: Path
    registration: Path
    views: Path
    scan: Path


def _perturbed(cell: CellModel) -> CellModel:
    """``cell`` with the offsets of joints 2, 3 and 5 off by 0.1, −0.1 and 0.2 mrad."""
    offsets = cell.robot.theta_offset + np.array([0.0, 1e-4, -1e-4, 0.0, 2e-4, 0.0])
    return CellModel(dataclasses.replace(cell.robot, theta_offset=offsets), cell.T_S_B, cell.c_E)


@pytest.fixture(scope="module")
def check(files: BladeFiles, run_files: RunFiles, small_run: SimulatedRun) -> CheckFiles:
    d = files.blade_dir.parent / "check"
    out = CheckFiles(d / "perturbed.json", d / "registration.json", d / "views.json", d / "check.npz")
    doc = load_document(run_files.result, CalibrationResultDocument)
    save_document(out.calibration, result_with(doc, calibrated=cell_to_spec(_perturbed(small_run.true))))
    code, _, stderr = run_cli(
        "register", files.scan, "--model", files.mesh, "--calibration", out.calibration,
        "--out", out.registration, *SAMPLING,
    )  # fmt: skip
    assert code == 0, stderr
    code, _, stderr = run_cli(
        "check-views", files.blade_dir / "path.json", "--registration", out.registration,
        "--calibration", out.calibration, "--per-strip", 2, "-o", out.views,
    )  # fmt: skip
    assert code == 0, stderr
    code, _, stderr = run_cli(
        "scan-blade", out.scan, "--model", files.mesh, "--seed", 5, *RAYS,
        "--at", out.views, "--clamping", files.scan.with_name("scan.clamping.json"),
    )  # fmt: skip
    assert code == 0, stderr
    return out


def _path_args(files: BladeFiles, check: CheckFiles, out_dir: Path) -> list[str | Path]:
    return [
        "path", files.blade_dir / "path.json", "--registration", check.registration,
        "--calibration", check.calibration, "--out-dir", out_dir,
    ]  # fmt: skip


def _check_args(files: BladeFiles, check: CheckFiles, scan: Path | None = None) -> list[str | Path]:
    return [
        "--check-scan",
        scan or check.scan,
        "--check-views",
        check.views,
        "--model",
        files.mesh,
        *SAMPLING,
    ]


def _contact_errors(small_run: SimulatedRun, files: BladeFiles, joints: Path) -> np.ndarray:
    """(N,) mm: how far each waypoint's contact point lands from the belt's, run on the true robot."""
    truth = read_clamping_truth(clamping_truth_path(files.scan))
    path = read_path(files.blade_dir / "path.json")
    q = np.array([w["q_rad"] for w in json.loads(joints.read_text(encoding="utf-8"))["waypoints"]])
    true = small_run.true
    T_E_W = np.array(truth.T_E_W_true)
    T_T_P = default_belt_frame() @ true.T_S_B @ forward_kinematics(true.robot, q) @ T_E_W @ path.T_W_P
    return np.linalg.norm(T_T_P[:, :3, 3], axis=1)


def test_check_views_are_planned_per_strip_and_scanned_next_to_the_belt(
    files: BladeFiles, check: CheckFiles, tmp_path: Path
) -> None:
    views = json.loads(check.views.read_text(encoding="utf-8"))
    path = read_path(files.blade_dir / "path.json")
    assert views["waypoints"] == len(path) and views["per_strip"] == 2 and views["retract_mm"] == 50.0
    assert views["registration"] == str(check.registration) and views["calibration"] == str(check.calibration)
    rows = views["views"]
    assert [r["strip"] for r in rows] == [0, 0, 1, 1, 2, 2, 3, 3]
    assert all(path.strip[r["waypoint"]] == r["strip"] and len(r["q_rad"]) == 6 for r in rows)

    with np.load(check.scan) as npz:
        q, pose_index = npz["q"], npz["pose_index"]
    np.testing.assert_array_equal(q, [r["q_rad"] for r in rows])  # scanned at the views' targets
    assert np.bincount(pose_index, minlength=8).min() > 1000  # every view sees the blade
    main_truth = read_clamping_truth(clamping_truth_path(files.scan))
    truth = read_clamping_truth(clamping_truth_path(check.scan))
    assert truth.T_E_W_true == main_truth.T_E_W_true and truth.check_views == str(check.views)
    assert (truth.blade, truth.seed, main_truth.check_views) == (main_truth.blade, 5, None)

    code, stdout, stderr = run_cli(
        "scan-blade", tmp_path / "nobelt.npz", "--model", files.mesh, *RAYS, "--at", check.views,
        "--no-belt", "--json",
    )  # fmt: skip
    assert code == 0, stderr
    out = json.loads(stdout)
    assert out["poses"] == 8 and not out["belt"] and out["belt_points"] == 0
    code, stdout, stderr = run_cli(
        "scan-blade", tmp_path / "belt.npz", "--model", files.mesh, *RAYS, "--at", check.views, "--json"
    )
    assert code == 0, stderr
    out = json.loads(stdout)
    assert out["belt"] and out["belt_points"] > 1000  # the belt is in view at the check views


def test_check_views_make_the_path_follow_the_calibration_error(
    files: BladeFiles, check: CheckFiles, small_run: SimulatedRun, tmp_path: Path
) -> None:
    plain, checked = tmp_path / "plain", tmp_path / "checked"
    code, stdout, stderr = run_cli(*_path_args(files, check, plain), "--json")
    assert code == 0, stderr
    assert "check_views" not in json.loads(stdout)  # without the options, as before
    code, stdout, stderr = run_cli(*_path_args(files, check, checked), *_check_args(files, check), "--json")
    assert code == 0, stderr
    figures = json.loads(stdout)["check_views"]
    assert figures["n_views"] == 8 and figures["n_accepted"] == 8 and figures["messages"] == []
    assert figures["accepted"] == [True] * 8 and None not in figures["shift"]
    # The calibration's error at the views (0.1–0.2 mrad on 1 m) moves the clamping by tens of µm.
    assert 0.01 < figures["shift_median"] <= figures["shift_max"] < 0.5  # mm, as on the bus
    assert figures["file"] == str(check.views) and figures["scan"] == str(check.scan)
    code, stdout, stderr = run_cli(*_path_args(files, check, tmp_path / "text"), *_check_args(files, check))
    # The prior's σ from the registration's view spread (no --prior-sigma), within its bounds.
    assert 0.005 <= figures["prior_sigma"] <= 0.3
    sigma = f"{figures['prior_sigma']:g}"
    assert code == 0 and f"check views  8 of 8 accepted (prior σ {sigma} mm): clamping moved" in stdout

    q_plain = np.array([w["q_rad"] for w in json.loads((plain / "joints.json").read_text())["waypoints"]])
    q_checked = np.array([w["q_rad"] for w in json.loads((checked / "joints.json").read_text())["waypoints"]])
    assert np.abs(q_checked - q_plain).max() > 1e-6
    # Run both on the true robot: the check views take out most of the calibration's error.
    e_plain = _contact_errors(small_run, files, plain / "joints.json")
    e_checked = _contact_errors(small_run, files, checked / "joints.json")
    rms_plain, rms_checked = np.sqrt(np.mean(e_plain**2)), np.sqrt(np.mean(e_checked**2))
    assert rms_plain > 0.05 and rms_checked < 0.5 * rms_plain


def test_check_views_out_of_reach_name_the_strip(
    files: BladeFiles, check: CheckFiles, tmp_path: Path
) -> None:
    far = default_belt_frame()
    far[2, 3] -= 1500.0
    belt, out = tmp_path / "belt.json", tmp_path / "views.json"
    belt.write_text(json.dumps({"T_T_S": far.tolist()}), encoding="utf-8")
    code, _, stderr = run_cli(
        "check-views", files.blade_dir / "path.json", "--registration", check.registration,
        "--calibration", check.calibration, "--belt", belt, "-o", out,
    )  # fmt: skip
    assert code == 1 and "check views refused: path: no waypoint of strip 0 can be reached" in stderr
    assert not out.exists()


def test_bad_check_inputs_exit_2_naming_the_file_and_field(
    files: BladeFiles, check: CheckFiles, tmp_path: Path
) -> None:
    views = json.loads(check.views.read_text(encoding="utf-8"))
    five = json.loads(json.dumps(views))
    five["views"][1]["q_rad"] = five["views"][1]["q_rad"][:5]
    six_both = json.loads(json.dumps(views))
    for row in six_both["views"]:
        row["q_rad"] = row["q_rad"][:5]
    late = json.loads(json.dumps(views))
    late["views"][0]["waypoint"] = 1000
    empty = {**views, "views": []}
    cases = [
        (five, "views[1].q_rad: 5 joints, views[0] has 6"),
        (six_both, "views[0].q_rad: 5 joints; the robot of"),
        (late, "views[0].waypoint: 1000, beyond the path's"),
        (empty, "views: List should have at least 1 item"),
    ]
    for i, (content, problem) in enumerate(cases):
        bad = tmp_path / f"views{i}.json"
        bad.write_text(json.dumps(content), encoding="utf-8")
        code, _, stderr = run_cli(
            *_path_args(files, check, tmp_path / "out"), "--check-scan", check.scan, "--check-views", bad,
            "--model", files.mesh,
        )  # fmt: skip
        assert code == 2 and stderr.startswith(f"grindcell: error: {bad}: ") and problem in stderr, stderr
    code, _, stderr = run_cli("scan-blade", tmp_path / "s.npz", *RAYS, "--at", tmp_path / "views3.json")
    assert code == 2 and f"{tmp_path / 'views3.json'}: views:" in stderr

    # The main scan (4 poses) is not a scan at the 8 check views; nor is one taken elsewhere.
    code, _, stderr = run_cli(
        *_path_args(files, check, tmp_path / "out"), *_check_args(files, check, files.scan)
    )
    assert code == 2 and f"{files.scan}: q: 4 poses; {check.views} has 8 check views" in stderr
    with np.load(check.scan) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["q"][3, 1] += 0.01
    moved = tmp_path / "moved.npz"
    np.savez(moved, **arrays)
    code, _, stderr = run_cli(*_path_args(files, check, tmp_path / "out"), *_check_args(files, check, moved))
    assert code == 2 and f"{moved}: q: pose 3 is 0.01 rad off check view 3 at joint 2" in stderr

    # Views planned on another calibration, or half of the options.
    other = tmp_path / "other-views.json"
    code, _, stderr = run_cli(
        "check-views", files.blade_dir / "path.json", "--registration", files.registration,
        "--calibration", files.calibration, "-o", other,
    )  # fmt: skip
    assert code == 0, stderr
    code, _, stderr = run_cli(
        *_path_args(files, check, tmp_path / "out"), "--check-scan", check.scan, "--check-views", other,
        "--model", files.mesh,
    )  # fmt: skip
    assert (
        code == 2 and f"{other}: calibration_sha256: the views were solved on {files.calibration}" in stderr
    )
    code, _, stderr = run_cli(*_path_args(files, check, tmp_path / "out"), "--check-scan", check.scan)
    assert code == 2 and "go together; missing --check-views, --model" in stderr
    assert not (tmp_path / "out").exists()


# Blade scans from ordinary files: a cloud per view (written here by hand, not by services.io), with
# the joint readings in a sidecar; clouds in the flange frame; a part on a fixture.


def _views(scan: Path) -> tuple[list[np.ndarray], np.ndarray]:
    with np.load(scan) as npz:
        points, index, q = npz["points_S"], npz["pose_index"], npz["q"]
    return [points[index == k] for k in range(len(q))], q


def _write_ascii_cloud(path: Path, p: np.ndarray) -> None:
    """PLY, PCD, XYZ (ASCII) and E57 (pye57) clouds, each written without services.io."""
    rows = "\n".join(" ".join(f"{v:.9g}" for v in row) for row in p) + "\n"
    suffix = path.suffix
    if suffix == ".ply":
        header = f"ply\nformat ascii 1.0\nelement vertex {len(p)}\nproperty float x\nproperty float y\n"
        path.write_text(header + "property float z\nend_header\n" + rows, encoding="ascii")
    elif suffix == ".pcd":
        header = (
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
            f"WIDTH {len(p)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(p)}\nDATA ascii\n"
        )
        path.write_text(header + rows, encoding="ascii")
    elif suffix == ".xyz":
        path.write_text(rows, encoding="ascii")
    else:
        import pye57

        m = p / 1000.0  # E57 is in metres by its standard; the reader converts at the door
        e57 = pye57.E57(str(path), mode="w")
        e57.write_scan_raw({"cartesianX": m[:, 0], "cartesianY": m[:, 1], "cartesianZ": m[:, 2]})
        e57.close()


@pytest.mark.parametrize("suffix", [".ply", ".pcd", ".xyz", ".e57"])
def test_a_blade_scan_reads_from_cloud_files_and_a_joints_sidecar(
    files: BladeFiles, tmp_path: Path, suffix: str
) -> None:
    from services.io.blade_files import read_blade_clouds

    clouds, q = _views(files.scan)
    paths = [tmp_path / f"view{k}{suffix}" for k in range(len(clouds))]
    for path, cloud in zip(paths, clouds, strict=True):
        _write_ascii_cloud(path, cloud.astype(np.float64))
    sidecar = tmp_path / "joints.csv"
    sidecar.write_text(
        "q1,q2,q3,q4,q5,q6\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in q) + "\n"
    )
    scan = read_blade_clouds(paths, sidecar)
    np.testing.assert_array_equal(scan.q, q)
    np.testing.assert_array_equal(np.bincount(scan.pose_index), [len(c) for c in clouds])
    tol = 1e-3 if suffix == ".e57" else 1e-4  # E57 stores float32 about the centroid
    np.testing.assert_allclose(scan.points_S, np.concatenate(clouds), atol=tol)


def test_bad_joint_sidecars_are_refused_naming_the_file(files: BladeFiles, tmp_path: Path) -> None:
    from services.io import DocumentError
    from services.io.blade_files import read_blade_clouds

    clouds, q = _views(files.scan)
    paths = [tmp_path / f"v{k}.xyz" for k in range(len(clouds))]
    for path, cloud in zip(paths, clouds, strict=True):
        _write_ascii_cloud(path, cloud.astype(np.float64))
    cases = [
        ({"q_rad": np.rad2deg(q).tolist()}, "the readings are rad, not degrees"),
        ({"q_rad": q[:-1].tolist()}, f"{len(q) - 1} rows for {len(q)} cloud files"),
        ({"q": q.tolist()}, "q_rad: expected a list of joint rows"),
    ]
    for i, (content, problem) in enumerate(cases):
        sidecar = tmp_path / f"joints{i}.json"
        sidecar.write_text(json.dumps(content), encoding="utf-8")
        with pytest.raises(DocumentError, match=problem) as err:
            read_blade_clouds(paths, sidecar)
        assert str(sidecar) in str(err.value)
    code, _, stderr = run_cli("register", *paths, "--model", files.mesh, "--calibration", files.calibration)
    assert code == 2 and "--joints: cloud files in {S} need the joint readings of each view" in stderr
    code, _, stderr = run_cli("register", files.scan, "--frame", "flange", "--model", files.mesh)
    assert code == 2 and "--frame flange: a .npz scan holds points_S in {S}" in stderr


def _flange_clouds(files: BladeFiles) -> tuple[list[np.ndarray], CellModel]:
    """The scan's views mapped into {E} here (T_E_S = (T_S_B · FK(q))⁻¹ on the calibration's cell)."""
    cell = load_result(files.calibration)[0].model
    clouds, q = _views(files.scan)
    T_S_E = cell.T_S_B @ forward_kinematics(cell.robot, q)
    mapped = []
    for cloud, T in zip(clouds, T_S_E, strict=True):
        p = cloud.astype(np.float64) - T[:3, 3]
        mapped.append(p @ T[:3, :3])  # R^T (p - t), row-wise
    return mapped, cell


def test_a_flange_frame_scan_and_a_fixture_scan_register(files: BladeFiles, tmp_path: Path) -> None:
    merged = np.array(read_registration(files.registration).registration.T_E_W)
    clouds_E, _ = _flange_clouds(files)
    flange = [tmp_path / f"e{k}.ply" for k in range(len(clouds_E))]
    for path, cloud in zip(flange, clouds_E, strict=True):
        _write_ascii_cloud(path, cloud)
    out = tmp_path / "flange.json"
    code, stdout, stderr = run_cli(
        "register", *flange, "--frame", "flange", "--model", files.mesh, "--out", out, *SAMPLING, "--json"
    )
    assert code == 0, stderr
    doc = json.loads(stdout)
    assert doc["schema_id"] == "grindcell.blade-registration/1" and doc["scan_frame"] == "flange"
    assert doc["calibration"] is None and doc["registration"]["accepted"]
    dt, dr = clamping_error(np.array(doc["registration"]["T_E_W"]), merged)
    assert dt < 0.01 and dr < 1e-5  # the same points, mapped outside grindcell
    # Mapped by nobody knows which calibration: no path from it.
    code, _, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", out, "--calibration", files.calibration
    )
    assert code == 2 and f"{out}: calibration_sha256: the scan was mapped with no calibration" in stderr

    # The same part on a fixture in front of the scanner: the clouds in {S}, no robot.
    T_S_X = np.eye(4)
    T_S_X[:3, :3] = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    T_S_X[:3, 3] = [40.0, -120.0, 900.0]
    fixture = [tmp_path / f"s{k}.xyz" for k in range(len(clouds_E))]
    for path, cloud in zip(fixture, clouds_E, strict=True):
        _write_ascii_cloud(path, cloud @ T_S_X[:3, :3].T + T_S_X[:3, 3])
    out = tmp_path / "fixture.json"
    code, stdout, stderr = run_cli(
        "register", *fixture, "--frame", "fixture", "--model", files.mesh, "--out", out, *SAMPLING, "--json"
    )
    assert code == 0, stderr
    doc = json.loads(stdout)
    assert doc["scan_frame"] == "fixture" and doc["registration"]["accepted"]
    dt, dr = clamping_error(np.array(doc["registration"]["T_E_W"]), T_S_X @ merged)
    assert dt < 0.01 and dr < 1e-5
    code, _, stderr = run_cli(
        "path", files.blade_dir / "path.json", "--registration", out, "--calibration", files.calibration
    )
    assert code == 2 and f"{out}: scan_frame: fixture" in stderr


def test_prior_nominal_takes_a_standoff_and_an_orientation(files: BladeFiles, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    code, stdout, stderr = run_cli(
        "register", files.scan, "--model", files.mesh, "--calibration", files.calibration, "--out", out,
        "--prior", "nominal", "--prior-standoff", "75", "--prior-rotvec-deg", "0,0,90", *SAMPLING, "--json",
    )  # fmt: skip
    assert code in (0, 1), stderr
    prior = np.array(json.loads(stdout)["T_E_W_prior"])
    np.testing.assert_allclose(prior[:3, 3], [0.0, 0.0, 75.0])
    np.testing.assert_allclose(
        prior[:3, :3], [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-12
    )
    code, _, stderr = run_cli(
        "register", files.scan, "--model", files.mesh, "--calibration", files.calibration, "--out", out,
        "--prior", "nominal", "--prior-rotvec-deg", "0,90",
    )  # fmt: skip
    assert code == 2 and "--prior-rotvec-deg: expected three numbers rx,ry,rz" in stderr


def test_cli_and_bus_give_the_same_verdict_on_the_same_scan(files: BladeFiles, tmp_path: Path) -> None:
    from schemas.path_transform import CarriedPath, CarriedScan, PathTransformRequest
    from services.path_transformer.handlers import Calibration, ModelCache, carried_scan, transform
    from services.path_transformer.settings import PathTransformerSettings

    lib, _ = load_result(files.calibration)
    cal = Calibration(lib.model, lib.prior, "test")
    clouds, q = _views(files.scan)
    arrays = {
        "points_S": np.concatenate(clouds),
        "pose_index": np.concatenate([np.full(len(c), k) for k, c in enumerate(clouds)]),
    }
    settings = PathTransformerSettings().registration()  # the service's defaults
    models = ModelCache(spacing=1.5, seed=0)
    for mesh, registration in (
        (files.mesh, files.registration),
        (tmp_path / "aviation" / "blade.stl", tmp_path / "wrong.json"),
    ):
        if not mesh.is_file():
            assert run_cli("blade", tmp_path / "aviation", "--kind", "aviation", *MESH)[0] == 0
            code, _, stderr = run_cli(
                "register", files.scan, "--model", mesh, "--calibration", files.calibration,
                "--out", registration, *SAMPLING,
            )  # fmt: skip
            assert code == 1, stderr
        cli = read_registration(registration).registration
        scan = CarriedScan(q=tuple(tuple(r) for r in q.tolist()))
        request = PathTransformRequest(request_id="same", mesh_file=str(mesh), scan=scan, path=CarriedPath())
        reply, _ = transform(
            request, models.get(read_mesh(mesh)), read_path(files.blade_dir / "path.json"), cal,
            carried_scan(scan, arrays), settings,
        )  # fmt: skip
        bus = reply.registration
        assert (bus.accepted, bus.message) == (cli.accepted, cli.message)
        assert reply.state == ("transformed" if cli.accepted else "refused")
        np.testing.assert_allclose(bus.T_E_W, cli.T_E_W, rtol=0, atol=1e-9)
        assert (bus.fitness, bus.overlap) == (cli.fitness, cli.overlap)
        # Two processes agree to ~1e-13 mm, not to the bit: Open3D's OpenMP reductions.
        np.testing.assert_allclose(bus.view_offsets, cli.view_offsets, rtol=0, atol=1e-9)
