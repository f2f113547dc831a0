"""Blade registrations through REST (path transformer faked; the real one is in tests/integration)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fake_bus import REFUSED_BLADE, FakeBus
from gateway_helpers import Gateway, open_gateway
from test_calibrations import poses

from libcal.blade import raster_path
from services.cell.blades import BladeSettings, named_blade
from services.io.blade_files import write_blade_scan, write_mesh, write_path

REG = {"job_order": "WO-5", "equipment": "CELL-03", "blade_serial": "BS-9", "blade": "nuclear-900"}


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Gateway]:
    tmp = tmp_path_factory.mktemp("reg")
    for gw in open_gateway(tmp, FakeBus(tmp / "runs")):
        body = {"job_order": "WO-1", "equipment": "CELL-03", "poses": poses(20, 1), "seed": 1}
        job = gw.client.post("/v1/calibration-jobs", json=body, headers=gw.headers()).json()
        done = gw.wait_job(job["id"], lambda j: j["status"] in ("succeeded", "failed"))
        assert done["status"] == "succeeded", done["error"]
        yield gw


def _wait(gw: Gateway, href: str) -> dict[str, Any]:
    for _ in range(400):
        reg: dict[str, Any] = gw.client.get(href, headers=gw.headers("read")).json()
        if reg["status"] not in ("queued", "running"):
            return reg
        time.sleep(0.05)
    raise AssertionError(reg)


def _upload(gw: Gateway, url: str, file: Path, media: str) -> str:
    headers = gw.headers(**{"Content-Type": media})
    r = gw.client.post(url, params={"name": file.stem}, content=file.read_bytes(), headers=headers)
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def test_needs_a_calibration(calibrated: Gateway) -> None:
    r = calibrated.client.post("/v1/blade-registrations", json=REG, headers=calibrated.headers())
    assert r.status_code == 409 and r.json()["type"].endswith("/no-active-calibration")
    bad = calibrated.client.post(
        "/v1/blade-registrations", json={**REG, "calibration": "cell1:v7"}, headers=calibrated.headers()
    )
    assert bad.status_code == 404


def test_registration_targets_downloadable(calibrated: Gateway) -> None:
    gw = calibrated
    body = {**REG, "calibration": "cell1:v1", "raster": {"strips_per_side": 2, "spacing": 30.0}}
    h = gw.headers(**{"Idempotency-Key": "reg-1"})
    r = gw.client.post("/v1/blade-registrations", json=body, headers=h)
    assert r.status_code == 202 and r.headers["Location"] == r.json()["href"]
    assert gw.client.post("/v1/blade-registrations", json=body, headers=h).json()["id"] == r.json()["id"]
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "succeeded" and reg["outcome"]["registration"]["fitness"] == 0.99
    assert reg["blade_serial"] == "BS-9" and reg["calibration"]["id"] == "cell1:v1"
    rapid = gw.client.get(reg["targets"]["rapid"], headers=gw.headers("read"))
    assert rapid.status_code == 200 and rapid.text.startswith("MODULE GrindPath")
    assert set(reg["targets"]) == {"rapid", "krl-src", "krl-dat", "csv", "json"}
    for fmt, start, suffix in (("krl-src", "DEF GrindPath", "src"), ("krl-dat", "DEFDAT GrindPath", "dat")):
        krl = gw.client.get(reg["targets"][fmt], headers=gw.headers("read"))
        assert krl.status_code == 200 and krl.text.startswith(start)
        assert krl.headers["content-disposition"].endswith(f'.{suffix}"')
    assert (
        gw.client.get(reg["targets"]["csv"], headers=gw.headers("read"))
        .headers["content-type"]
        .startswith("text/csv")
    )
    message, _ = gw.bus.transforms[-1]
    assert (
        message.calibration.kind == "inline"
        and message.path.kind == "raster"
        and message.blade == "nuclear-900"
    )
    listed = gw.client.get(
        "/v1/blade-registrations", params={"blade_serial": "BS-9"}, headers=gw.headers("read")
    )
    assert reg["id"] in [i["id"] for i in listed.json()["items"]]


def test_refused_registration_keeps_figures_and_has_no_targets(calibrated: Gateway) -> None:
    gw = calibrated
    r = gw.client.post(
        "/v1/blade-registrations",
        json={**REG, "blade": REFUSED_BLADE, "calibration": "cell1:v1"},
        headers=gw.headers(),
    )
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "refused" and "fitness" in reg["error"]["detail"]
    assert reg["outcome"]["registration"]["fitness"] == 0.1 and reg["targets"] is None
    assert gw.client.get(f"{reg['href']}/targets", headers=gw.headers("read")).status_code == 409


def test_uploaded_model_and_path_travel_in_the_frame(calibrated: Gateway, tmp_path: Path) -> None:
    gw = calibrated
    blade = named_blade("nuclear-900", BladeSettings(blade_n_span=20, blade_n_chord=12))
    write_mesh(tmp_path / "b.stl", blade.mesh)
    write_path(tmp_path / "p.csv", raster_path(blade.spec, strips_per_side=1, spacing=50.0))
    model_id = _upload(gw, "/v1/blade-models", tmp_path / "b.stl", "model/stl")
    path_id = _upload(gw, "/v1/paths", tmp_path / "p.csv", "text/csv")
    body = {
        **REG,
        "blade": None,
        "blade_model_id": model_id,
        "path_id": path_id,
        "scan_poses": poses(2, 3),
        "calibration": "cell1:v1",
    }
    r = gw.client.post("/v1/blade-registrations", json=body, headers=gw.headers())
    assert r.status_code == 202, r.text
    assert _wait(gw, r.json()["href"])["status"] == "succeeded"
    message, arrays = gw.bus.transforms[-1]
    assert message.blade is None and message.path.kind == "inline"
    assert arrays["mesh_faces"].shape[1] == 3 and arrays["path_T_W_P"].shape[1:] == (4, 4)
    np.testing.assert_array_equal(arrays["mesh_faces"].dtype, np.int64)
    missing = gw.client.post(
        "/v1/blade-registrations", json={**body, "path_id": "p-none"}, headers=gw.headers()
    )
    assert missing.status_code == 404
    both = gw.client.post(
        "/v1/blade-registrations", json={**body, "blade": "nuclear-900"}, headers=gw.headers()
    )
    assert both.status_code == 422


def test_uploaded_scan_travels_in_the_frame(calibrated: Gateway, tmp_path: Path) -> None:
    """scan_source upload: the uploaded scan's points and pose indices go in the frame, its joint
    readings as a carried scan; nothing is scanned."""
    gw = calibrated
    rng = np.random.default_rng(4)
    points = rng.normal(0.0, 40.0, (500, 3)).astype(np.float32)
    index, q = np.arange(500, dtype=np.int64) % 4, np.asarray(poses(4, 5))
    write_blade_scan(tmp_path / "taken.npz", points, index, q)
    npz = "application/vnd.grindcell.blade-scan+npz"
    scan_id = _upload(gw, "/v1/blade-scans", tmp_path / "taken.npz", npz)
    body = {**REG, "calibration": "cell1:v1", "scan_source": "upload", "scan_id": scan_id}
    r = gw.client.post("/v1/blade-registrations", json=body, headers=gw.headers())
    assert r.status_code == 202, r.text
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "succeeded" and reg["request"]["scan_id"] == scan_id
    assert reg["outcome"]["scan"] == {"source": "inline", "n_poses": 4, "n_points": 500, "archive": None}
    message, arrays = gw.bus.transforms[-1]
    assert message.scan.kind == "inline" and message.blade == "nuclear-900"
    np.testing.assert_array_equal(np.asarray(message.scan.q), q)
    np.testing.assert_array_equal(arrays["points_S"], points)
    np.testing.assert_array_equal(arrays["pose_index"], index)
    assert arrays["points_S"].dtype == np.float32 and arrays["pose_index"].dtype == np.int64


@pytest.mark.parametrize(
    ("change", "status"),
    [
        ({"scan_source": "upload"}, 422),  # no scan_id
        ({"scan_id": "s-0"}, 422),  # scan_id without scan_source upload
        ({"scan_source": "upload", "scan_id": "s-none"}, 404),  # no such upload
        ({"scan_source": "upload", "scan_id": "s-0", "scan_poses": [[0.0] * 6]}, 422),
        ({"scan_source": "camera"}, 422),
        ({"check_views_per_strip": 11}, 422),
        ({"check_views_per_strip": -1}, 422),
        ({"check_retract": -5.0}, 422),
        ({"check_prior_sigma": 0.0}, 422),
    ],
)
def test_uploaded_scan_requests_checked(calibrated: Gateway, change: dict[str, Any], status: int) -> None:
    gw = calibrated
    before = len(gw.bus.transforms)
    body = {**REG, "calibration": "cell1:v1", **change}
    r = gw.client.post("/v1/blade-registrations", json=body, headers=gw.headers())
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert len(gw.bus.transforms) == before


def test_registration_dispatch_carries_the_requesters_id(calibrated: Gateway) -> None:
    gw = calibrated
    body = {**REG, "calibration": "cell1:v1", "raster": {"strips_per_side": 1, "spacing": 40.0}}
    r = gw.client.post(
        "/v1/blade-registrations", json=body, headers=gw.headers(**{"X-Correlation-ID": "mes-r1"})
    )
    assert r.json()["correlation_id"] == "mes-r1"
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "succeeded" and reg["correlation_id"] == "mes-r1"
    assert ("transform", {"job_id": reg["id"], "correlation_id": "mes-r1"}) in gw.bus.dispatched


def test_check_views_travel_with_a_scan_now_and_their_figures_show_in_the_outcome(
    calibrated: Gateway,
) -> None:
    gw = calibrated
    body = {**REG, "calibration": "cell1:v1", "check_views_per_strip": 2, "check_retract": 30.0}
    r = gw.client.post("/v1/blade-registrations", json=body, headers=gw.headers())
    assert r.status_code == 202, r.text
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "succeeded"
    assert reg["request"]["check_views_per_strip"] == 2 and reg["request"]["check_prior_sigma"] is None
    message, _ = gw.bus.transforms[-1]
    assert message.scan.kind == "scanner"
    assert (message.scan.check_views_per_strip, message.scan.check_retract) == (2, 30.0)
    assert message.scan.check_prior_sigma is None  # the path transformer takes it from the view spread
    checks = reg["outcome"]["check_views"]
    assert checks["n_views"] == checks["n_accepted"] == 8 and checks["retract"] == 30.0
    assert checks["shift_median"] == 0.03 and checks["messages"] == []


def test_without_check_views_none_are_asked_for(calibrated: Gateway) -> None:
    gw = calibrated
    r = gw.client.post(
        "/v1/blade-registrations", json={**REG, "calibration": "cell1:v1"}, headers=gw.headers()
    )
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "succeeded" and reg["outcome"]["check_views"] is None
    message, _ = gw.bus.transforms[-1]
    assert message.scan.kind == "scanner" and message.scan.check_views_per_strip == 0


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"check_views_per_strip": 1}, "check_views_per_strip"),
        ({"check_retract": 20.0}, "check_retract"),
        ({"check_prior_sigma": 0.05}, "check_prior_sigma"),
    ],
)
def test_check_views_with_an_uploaded_scan_are_rejected_naming_the_field(
    calibrated: Gateway, change: dict[str, Any], named: str
) -> None:
    gw = calibrated
    before = len(gw.bus.transforms)
    body = {**REG, "calibration": "cell1:v1", "scan_source": "upload", "scan_id": "s-0", **change}
    r = gw.client.post("/v1/blade-registrations", json=body, headers=gw.headers())
    assert r.status_code == 422, r.text
    assert named in r.json()["detail"] and "scan_source scan" in r.json()["detail"]
    assert len(gw.bus.transforms) == before
    # Off (0) says nothing about check views and is accepted with an upload: the 404 of the scan id.
    off = {
        **REG,
        "calibration": "cell1:v1",
        "scan_source": "upload",
        "scan_id": "s-0",
        "check_views_per_strip": 0,
    }
    assert gw.client.post("/v1/blade-registrations", json=off, headers=gw.headers()).status_code == 404


def test_a_reply_answering_another_request_is_not_recorded(
    calibrated: Gateway, monkeypatch: pytest.MonkeyPatch
) -> None:
    gw = calibrated
    real = gw.bus.transform

    def forged(message: Any, arrays: Any) -> Any:
        return real(message, arrays).model_copy(update={"request_id": "br-someone-else"})

    monkeypatch.setattr(gw.bus, "transform", forged)
    r = gw.client.post(
        "/v1/blade-registrations", json={**REG, "calibration": "cell1:v1"}, headers=gw.headers()
    )
    reg = _wait(gw, r.json()["href"])
    assert reg["status"] == "failed" and reg["targets"] is None and reg["outcome"] is None
    assert "answers request 'br-someone-else', not this one" in reg["error"]["detail"]
