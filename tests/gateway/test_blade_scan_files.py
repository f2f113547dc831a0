"""``POST /v1/blade-scan-registrations``: blade scans as ordinary point-cloud files (written here by
Open3D and pye57, not by grindcell's writers) with a joints sidecar, in the flange frame or of a
part on a fixture, registered through the real app; the refusals; the same verdict and figures as
``grindcell register`` on the same files.

The blade and its scan are simulated by ``grindcell blade`` / ``scan-blade`` (the simulated cell's
true robot); the calibration is a gateway calibration job's result with its calibrated cell
replaced by that truth, so the registered clamping can be compared with the true one.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import open3d as o3d
import pye57
import pytest
from fake_bus import FakeBus
from gateway_helpers import Gateway, open_gateway
from test_calibrations import poses
from typer.testing import CliRunner

from libcal.kinematics import forward_kinematics
from libcal.simulation import clamping_error, paper_cell
from services.cli.main import app as cli_app
from services.io import cell_to_spec, result_with, save_document

URL = "/v1/blade-scan-registrations"
SPACING = "1.5"  # mm: a coarse CAD sampling keeps each registration near a second


@dataclass(frozen=True)
class Scan:
    """The views (mm, {S}) and readings (rad) of a simulated scan, its true clamping, the files."""

    views: list[np.ndarray]
    q: np.ndarray
    T_E_W_true: np.ndarray
    mesh: Path
    calibration: Path


@dataclass(frozen=True)
class Cell:
    gw: Gateway
    scan: Scan
    model_id: str
    tmp: Path


def _cli(*args: str | Path) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli_app, [str(a) for a in args])
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def cell(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cell]:
    tmp = tmp_path_factory.mktemp("bladefiles")
    blade, npz = tmp / "blade", tmp / "scan.npz"
    assert _cli("blade", blade, "--n-span", "60", "--n-chord", "40")[0] == 0
    code, _, stderr = _cli(
        "scan-blade", npz, "--model", blade / "blade.stl", "--seed", "4", "--rays-x", "160", "--rays-y", "100"
    )
    assert code == 0, stderr
    with np.load(npz) as arrays:
        points, index, q = arrays["points_S"], arrays["pose_index"], arrays["q"]
    truth = json.loads(npz.with_name("scan.clamping.json").read_text())
    for gw in open_gateway(tmp, FakeBus(tmp / "runs"), gateway_max_upload_bytes=16 << 20):
        body = {"job_order": "WO-1", "equipment": "CELL-03", "poses": poses(20, 1), "seed": 1}
        job = gw.client.post("/v1/calibration-jobs", json=body, headers=gw.headers()).json()
        done = gw.wait_job(job["id"], lambda j: j["status"] in ("succeeded", "failed"))
        assert done["status"] == "succeeded", done["error"]
        store = gw.client.app.state.store  # type: ignore[attr-defined]
        doc = result_with(
            store.load("cell1", 1).document, ("cell_id", "version"), calibrated=cell_to_spec(paper_cell()[0])
        )
        assert store.add(doc, "cell1").stored.version == 2
        save_document(tmp / "truth.json", doc)
        headers = gw.headers(**{"Content-Type": "model/stl"})
        mesh = blade / "blade.stl"
        r = gw.client.post(
            "/v1/blade-models", params={"name": "nuclear"}, content=mesh.read_bytes(), headers=headers
        )
        assert r.status_code == 201, r.text
        views = [points[index == k].astype(np.float64) for k in range(len(q))]
        scan = Scan(views, q, np.asarray(truth["T_E_W_true"]), mesh, tmp / "truth.json")
        yield Cell(gw, scan, r.json()["id"], tmp)


def write_cloud(path: Path, points: np.ndarray) -> Path:
    """A cloud written by Open3D (PLY, PCD, XYZ) or pye57 (E57, metres), not by services.io."""
    if path.suffix == ".e57":
        e57 = pye57.E57(str(path), mode="w")
        m = points / 1000.0
        e57.write_scan_raw({"cartesianX": m[:, 0], "cartesianY": m[:, 1], "cartesianZ": m[:, 2]})
        e57.close()
    else:
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        assert o3d.io.write_point_cloud(str(path), cloud)
    return path


_CRC32C = []
for _i in range(256):
    _c = _i
    for _ in range(8):
        _c = (_c >> 1) ^ 0x82F63B78 if _c & 1 else _c >> 1
    _CRC32C.append(_c)


def _crc32c(data: bytes) -> int:
    c = 0xFFFFFFFF
    for x in data:
        c = _CRC32C[(c ^ x) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def e57_declaring(path: Path, points: np.ndarray, count: int) -> Path:
    """An E57 of ``points`` (pye57) whose header then declares ``count`` points: the record count
    edited in its XML (the indentation before ``<points>`` makes room), the pages' CRC-32C redone
    (E57: 1020 bytes of data and a big-endian CRC-32C per 1024-byte page)."""
    write_cloud(path, points)
    raw = bytearray(path.read_bytes())
    logical = bytearray(b"".join(raw[k : k + 1020] for k in range(0, len(raw), 1024)))
    old, new = f'recordCount="{len(points)}"'.encode(), f'recordCount="{count}"'.encode()
    at = logical.index(old)
    pad = logical.rindex(b"\n      <points", 0, at) + 1
    grow = len(new) - len(old)
    assert logical[pad : pad + grow] == b" " * grow
    logical[pad : at + len(old)] = logical[pad + grow : at] + new
    for k in range(len(raw) // 1024):
        page = bytes(logical[k * 1020 : (k + 1) * 1020])
        raw[k * 1024 : k * 1024 + 1024] = page + _crc32c(page).to_bytes(4, "big")
    path.write_bytes(bytes(raw))
    return path


def write_joints(path: Path, q: np.ndarray) -> Path:
    if path.suffix == ".json":
        path.write_text(json.dumps({"q_rad": q.tolist()}), encoding="utf-8")
    else:
        with path.open("w", newline="") as f:
            out = csv.writer(f)
            out.writerow([f"q{i + 1}" for i in range(q.shape[1])])
            out.writerows([[repr(float(v)) for v in row] for row in q])
    return path


def post(c: Cell, clouds: list[Path], joints: Path | None = None, **params: str) -> httpx.Response:
    files = [("cloud", (p.name, p.read_bytes(), "application/octet-stream")) for p in clouds]
    if joints is not None:
        files.append(("joints", (joints.name, joints.read_bytes(), "application/octet-stream")))
    query = {"blade_model_id": c.model_id, "model_spacing": SPACING, **params}
    return c.gw.client.post(URL, params=query, files=files, headers=c.gw.headers())


def _clouds(c: Cell, folder: str, suffix: str, views: list[np.ndarray]) -> list[Path]:
    d = c.tmp / folder
    d.mkdir(exist_ok=True)
    return [write_cloud(d / f"view{k}{suffix}", v) for k, v in enumerate(views)]


def _accepted(r: httpx.Response) -> dict[str, Any]:
    assert r.status_code == 200, r.text
    doc: dict[str, Any] = r.json()
    assert doc["schema_id"] == "grindcell.blade-registration/1"
    assert doc["registration"]["accepted"], doc["registration"]["message"]
    return doc


@pytest.mark.parametrize(
    ("suffix", "sidecar"), [(".ply", ".csv"), (".pcd", ".json"), (".xyz", ".csv"), (".e57", ".json")]
)
def test_each_cloud_format_registers_with_a_joints_sidecar(cell: Cell, suffix: str, sidecar: str) -> None:
    clouds = _clouds(cell, f"s{suffix[1:]}", suffix, cell.scan.views)
    joints = write_joints(cell.tmp / f"s{suffix[1:]}" / f"joints{sidecar}", cell.scan.q)
    doc = _accepted(post(cell, clouds, joints, calibration="cell1:v2"))
    assert doc["scan_frame"] == "scanner-robot" and doc["calibration"] == "cell1:v2"
    assert doc["scan"] == ", ".join(p.name for p in clouds)
    dt, dr = clamping_error(np.asarray(doc["registration"]["T_E_W"]), cell.scan.T_E_W_true)
    assert dt < 0.05 and dr < 1e-4, (dt, dr)


def _flange_views(c: Cell) -> list[np.ndarray]:
    """The views mapped into {E} here with the true robot: p_E = T_S_E⁻¹ · p_S."""
    true = paper_cell()[0]
    T_S_E = true.T_S_B @ forward_kinematics(true.robot, c.scan.q)
    return [(v - T[:3, 3]) @ T[:3, :3] for v, T in zip(c.scan.views, T_S_E, strict=True)]


def test_a_flange_frame_scan_and_a_fixture_scan_register(cell: Cell) -> None:
    views_E = _flange_views(cell)
    doc = _accepted(
        post(cell, _clouds(cell, "flange", ".ply", views_E), frame="flange", calibration="cell1:v2")
    )
    assert doc["scan_frame"] == "flange" and doc["calibration"] == "cell1:v2"  # recorded, as --calibration
    T_E_W = np.asarray(doc["registration"]["T_E_W"])
    dt, dr = clamping_error(T_E_W, cell.scan.T_E_W_true)
    assert dt < 0.05 and dr < 1e-4, (dt, dr)

    # The same part on a fixture in front of the scanner: clouds in {S}, no robot; T_E_W is {W} in {S}.
    T_S_X = np.eye(4)
    T_S_X[:3, :3] = [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]
    T_S_X[:3, 3] = [40.0, -120.0, 900.0]
    views_S = [v @ T_S_X[:3, :3].T + T_S_X[:3, 3] for v in views_E]
    doc = _accepted(post(cell, _clouds(cell, "fixture", ".pcd", views_S), frame="fixture"))
    assert doc["scan_frame"] == "fixture" and doc["calibration"] is None and doc["calibration_sha256"] is None
    dt, dr = clamping_error(np.asarray(doc["registration"]["T_E_W"]), T_S_X @ cell.scan.T_E_W_true)
    assert dt < 0.05 and dr < 1e-4, (dt, dr)


def test_cli_and_rest_give_the_same_verdict_and_figures(cell: Cell) -> None:
    clouds = _clouds(cell, "same", ".xyz", cell.scan.views)
    joints = write_joints(cell.tmp / "same" / "joints.csv", cell.scan.q)
    out = cell.tmp / "same" / "cli.json"
    prior = {"prior_standoff": "65", "prior_rotvec_deg": "0,0,2"}
    rest = post(cell, clouds, joints, calibration="cell1:v2", **prior)
    assert rest.status_code == 200, rest.text
    code, _, stderr = _cli(
        "register", *clouds, "--joints", joints, "--calibration", cell.scan.calibration,
        "--model", cell.scan.mesh, "--model-spacing", SPACING, "--prior", "nominal",
        "--prior-standoff", "65", "--prior-rotvec-deg", "0,0,2", "--out", out,
    )  # fmt: skip
    cli = json.loads(out.read_text())
    assert code == (0 if cli["registration"]["accepted"] else 1), stderr
    got = rest.json()
    assert got["calibration_sha256"] == cli["calibration_sha256"] and got["T_E_W_prior"] == cli["T_E_W_prior"]
    a, b = (dict(d["registration"]) for d in (got, cli))
    assert a.pop("timings").keys() == b.pop("timings").keys()
    _same(a, b)  # verdict, message, T_E_W, fitness, RMSE, overlap, covariance


def _same(a: Any, b: Any, where: str = "registration") -> None:
    """``a`` and ``b`` equal but for floats, which agree to 1e-9 relative: two processes register
    alike to ~1e-13, not to the bit (Open3D's OpenMP reductions)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for key in a:
            _same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert isinstance(b, float) and abs(a - b) <= 1e-9 * max(1.0, abs(a)), (where, a, b)
    else:
        assert a == b, (where, a, b)


def _stored(c: Cell) -> dict[str, bytes]:
    root = c.gw.settings.gateway_data_dir
    skip = ("gateway.db", "computed")
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and not any(part.startswith(skip) for part in p.relative_to(root).parts)
    }


@pytest.mark.slow  # ~12 s: a score of refusals, each through a worker process
def test_unusable_scans_are_refused_naming_the_file_and_store_nothing(cell: Cell) -> None:
    d = cell.tmp / "bad"
    d.mkdir()
    views, q = cell.scan.views, cell.scan.q
    xyz = [write_cloud(d / f"v{k}.xyz", v) for k, v in enumerate(views)]
    stl = d / "v0.stl"
    stl.write_bytes(cell.scan.mesh.read_bytes())
    short = d / "short.ply"
    short.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\nproperty float x\n"
                      b"property float y\nproperty float z\nend_header\n" + bytes(120))  # fmt: skip
    huge = e57_declaring(d / "huge.e57", views[0][:500], 900_000_000)
    before = _stored(cell)
    n = len(q)
    fixture = {"frame": "fixture"}
    cases: list[tuple[list[Path], Path | None, dict[str, str], str]] = [
        ([stl], write_joints(d / "j1.csv", q[:1]), {}, "cloud v0.stl: unknown point-cloud format '.stl'"),
        (xyz, write_joints(d / "j3.csv", q[:-1]), {},
         f"joints j3.csv: joint readings: {n - 1} rows for {n} cloud files"),
        (xyz, None, {}, "joints: cloud files in {S} need the joint readings of each view"),
        (xyz, write_joints(d / "deg.json", np.rad2deg(q)), {}, "joints deg.json: joint readings: "),
        (xyz, write_joints(d / "j7.csv", np.zeros((n, 7))), {},
         "joints j7.csv: q: 7 readings per pose; the robot of calibration cell1:v2 has 6 joints"),
        (xyz, write_joints(d / "j.csv", q), {"frame": "flange"},
         "joints: a flange scan needs no joint readings"),
        ([short], None, fixture, "cloud short.ply: truncated: the header declares 1000000000 points"),
        ([huge], None, fixture,
         "cloud huge.e57: data3D[0]: the header declares 900000000 points; the file's"),
        (xyz, None, {**fixture, "prior_standoff": "60", "prior_rotvec_deg": "0,90"},
         "prior_rotvec_deg: expected three numbers rx,ry,rz"),
        (xyz, None, {"frame": "wrist"}, "frame: Input should be 'scanner-robot', 'flange' or 'fixture'"),
    ]  # fmt: skip
    for clouds, joints, params, detail in cases:
        query = params if "frame" in params else {"calibration": "cell1:v2", **params}
        r = post(cell, clouds, joints, **query)
        assert r.status_code == 422, r.text
        assert detail in r.json()["detail"] and "\n" not in r.json()["detail"], (detail, r.json()["detail"])
    assert "rad, not degrees" in post(cell, xyz, d / "deg.json", calibration="cell1:v2").json()["detail"]
    missing = cell.gw.client.post(
        URL, params={"blade_model_id": "b-nope", **fixture}, files=[("cloud", ("a.xyz", b"1 2 3\n"))],
        headers=cell.gw.headers(),
    )  # fmt: skip
    assert missing.status_code == 404 and "no blade-model 'b-nope'" in missing.json()["detail"]
    not_form = cell.gw.client.post(
        URL, params={"blade_model_id": cell.model_id}, content=b"1 2 3\n",
        headers=cell.gw.headers(**{"Content-Type": "text/plain"}),
    )  # fmt: skip
    assert not_form.status_code == 415
    unknown = cell.gw.client.post(
        URL, params={"blade_model_id": cell.model_id, **fixture},
        files=[("scan", ("a.xyz", b"1 2 3\n"))], headers=cell.gw.headers(),
    )  # fmt: skip
    assert unknown.status_code == 422 and unknown.json()["detail"].startswith("scan: unknown form part")
    reader = cell.gw.client.post(
        URL, params={"blade_model_id": cell.model_id}, headers=cell.gw.headers("read")
    )
    assert reader.status_code == 403
    assert _stored(cell) == before


def test_cloud_files_upload_as_a_blade_scan_that_a_registration_takes_with_a_prior(cell: Cell) -> None:
    """``POST /v1/blade-scans`` takes the cloud files and sidecar too (stored as the .npz); the
    registration that plans the path carries them and the nominal prior to the path transformer."""
    gw = cell.gw
    clouds = _clouds(cell, "upload", ".ply", cell.scan.views)
    joints = write_joints(cell.tmp / "upload" / "joints.json", cell.scan.q)
    files = [("cloud", (p.name, p.read_bytes())) for p in clouds] + [
        ("joints", (joints.name, joints.read_bytes()))
    ]
    r = gw.client.post("/v1/blade-scans", params={"name": "ply-scan"}, files=files, headers=gw.headers())
    assert r.status_code == 201, r.text
    scan = r.json()
    assert scan["media_type"] == "application/vnd.grindcell.blade-scan+npz"
    assert scan["summary"]["poses"] == len(cell.scan.q) and scan["summary"]["files"] == [
        p.name for p in clouds
    ]
    bad = gw.client.post(
        "/v1/blade-scans", params={"name": "no-joints"}, files=files[:-1], headers=gw.headers()
    )
    assert (
        bad.status_code == 422
        and "joints: cloud files in {S} need the joint readings" in bad.json()["detail"]
    )
    assert "no-joints" not in {
        a["name"] for a in gw.client.get("/v1/blade-scans", headers=gw.headers()).json()["items"]
    }

    waypoints = (cell.scan.mesh.parent / "path.json").read_bytes()
    path = gw.client.post(
        "/v1/paths", params={"name": "nuclear-path"}, content=waypoints,
        headers=gw.headers(**{"Content-Type": "application/json"}),
    )  # fmt: skip
    assert path.status_code == 201, path.text
    body = {
        "job_order": "WO-7", "equipment": "CELL-03", "blade_serial": "BS-7",
        "blade_model_id": cell.model_id, "path_id": path.json()["id"], "scan_source": "upload",
        "scan_id": scan["id"], "calibration": "cell1:v2", "prior_standoff": 65.0,
        "prior_rotvec_deg": [0.0, 0.0, 90.0],
    }  # fmt: skip
    r = gw.client.post("/v1/blade-registrations", json=body, headers=gw.headers())
    assert r.status_code == 202, r.text
    for _ in range(400):
        reg = gw.client.get(r.json()["href"], headers=gw.headers("read")).json()
        if reg["status"] not in ("queued", "running"):
            break
        time.sleep(0.05)
    assert reg["status"] == "succeeded", reg
    message, arrays = gw.bus.transforms[-1]
    np.testing.assert_allclose(arrays["points_S"], np.concatenate(cell.scan.views), atol=1e-4)
    np.testing.assert_array_equal(np.asarray(message.scan.q), cell.scan.q)
    prior = np.asarray(message.T_E_W_prior)
    np.testing.assert_allclose(prior[:3, 3], [0.0, 0.0, 65.0])
    np.testing.assert_allclose(
        prior[:3, :3], [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-12
    )
    lone = {k: v for k, v in body.items() if k != "prior_standoff"}
    r = gw.client.post("/v1/blade-registrations", json=lone, headers=gw.headers())
    assert r.status_code == 422 and "give prior_standoff too" in r.json()["detail"]


def _form(files: list[tuple[str, tuple[str | None, bytes]]]) -> tuple[bytes, str]:
    request = httpx.Request("POST", "http://gateway/", files=files)
    return request.read(), request.headers["content-type"]


def test_the_form_is_read_part_by_part_and_bad_forms_are_refused_naming_the_part() -> None:
    from services.gateway.problems import ProblemError
    from services.gateway.scan_files import MAX_VIEWS, form_files

    blob = bytes(range(256)) * 40 + b"\r\n--boundary-like\r\n"  # binary, with CR LF and dashes
    clouds, joints = form_files(
        *_form([("cloud", ("../../etc/a b.e57", blob)), ("joints", ("q.csv", b"0\n"))])
    )
    assert clouds == [("a_b.e57", blob)] and joints == ("q.csv", b"0\n")
    cases = [
        ([("cloud", ("v.xyz", b"1 2 3\n")), ("cloud", ("v.xyz", b"4 5 6\n"))],
         "cloud: the file name 'v.xyz' is given twice"),
        ([("cloud", (None, b"1 2 3\n"))], "cloud: a file part needs a file name"),
        ([("joints", ("q.csv", b"0\n"))], "cloud: no cloud files; give one cloud part per view"),
        ([("cloud", ("v.xyz", b"1\n")), ("joints", ("a.csv", b"0\n")), ("joints", ("b.csv", b"0\n"))],
         "joints: one sidecar of joint readings, not several"),
        ([("cloud", (f"v{k}.xyz", b"1 2 3\n")) for k in range(MAX_VIEWS + 1)],
         f"cloud: {MAX_VIEWS + 1} cloud files; at most {MAX_VIEWS} views"),
    ]  # fmt: skip
    for files, detail in cases:
        with pytest.raises(ProblemError) as err:
            form_files(*_form(files))  # type: ignore[arg-type]
        assert err.value.status == 422 and err.value.detail.startswith(detail), err.value.detail
    with pytest.raises(ProblemError, match="not multipart/form-data with a boundary"):
        form_files(b"1 2 3\n", "multipart/form-data")
