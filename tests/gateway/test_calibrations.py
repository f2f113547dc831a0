"""Calibrations through REST: history, active, activation with the verdict, compare, export, report."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fake_bus import FakeBus
from gateway_helpers import Gateway, open_gateway

from libcal import MeasurementVolume
from libcal.planning import physical_poses
from libcal.simulation import paper_cell


def poses(n: int, seed: int) -> list[list[float]]:
    """``n`` joint targets that keep the sphere in the scanner's view."""
    q = physical_poses(paper_cell()[1], MeasurementVolume(), n, np.random.default_rng(seed))
    return q.tolist()


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Gateway, list[dict[str, Any]]]]:
    tmp = tmp_path_factory.mktemp("cal")
    for gw in open_gateway(tmp, FakeBus(tmp / "runs")):
        jobs = []
        for seed in (1, 2):
            body = {"job_order": f"WO-{seed}", "equipment": "CELL-03", "poses": poses(20, seed), "seed": seed}
            job = gw.client.post("/v1/calibration-jobs", json=body, headers=gw.headers()).json()
            jobs.append(gw.wait_job(job["id"], lambda j: j["status"] in ("succeeded", "failed")))
        assert [j["status"] for j in jobs] == ["succeeded", "succeeded"], [j["error"] for j in jobs]
        yield gw, jobs


def test_history_and_activation(calibrated: tuple[Gateway, list[dict[str, Any]]]) -> None:
    gw, jobs = calibrated
    h = gw.headers("read")
    history = gw.client.get("/v1/cells/cell1/calibrations", headers=h).json()
    assert [c["version"] for c in history["items"]] == [1, 2] and history["problems"] == []
    assert gw.client.get("/v1/cells/cell1/calibrations/active", headers=h).status_code == 404
    assert gw.client.get("/v1/cells/other/calibrations", headers=h).status_code == 404
    cal = gw.client.get(jobs[0]["result"]["href"], headers=h).json()
    activate = f"{cal['links']['activate']}"
    r = gw.client.post(activate, json={}, headers=gw.headers())
    if cal["verdict"]["accepted"]:
        assert r.status_code == 200 and r.json()["forced"] is False
    else:
        assert r.status_code == 409 and "no-go" in r.json()["detail"]
        assert gw.client.post(activate, json={"force": True}, headers=gw.headers()).status_code == 403
        r = gw.client.post(activate, json={"force": True}, headers=gw.headers("admin"))
        assert r.status_code == 200 and r.json()["forced"] is True
    active = gw.client.get("/v1/cells/cell1/calibrations/active", headers=h).json()
    assert active["id"] == cal["id"] and active["active"] is True


def test_compare_and_export(calibrated: tuple[Gateway, list[dict[str, Any]]]) -> None:
    gw, jobs = calibrated
    h = gw.headers("read")
    a, b = (j["result"]["id"] for j in jobs)
    r = gw.client.get(f"/v1/calibrations/{b}/compare", params={"other": a, "poses": 50}, headers=h)
    assert r.status_code == 200 and r.json()["n"] == 50 and 0 < r.json()["rms_mm"] < 1.0
    dh = gw.client.get(f"/v1/calibrations/{a}/export", params={"format": "dh"}, headers=h)
    assert dh.status_code == 200 and dh.headers["content-type"].startswith("text/csv")
    assert "attachment" in dh.headers["content-disposition"] and len(dh.text.splitlines()) > 6
    urdf = gw.client.get(f"/v1/calibrations/{a}/export", params={"format": "urdf"}, headers=h)
    assert urdf.status_code == 200 and "<robot" in urdf.text
    assert gw.client.get(f"/v1/calibrations/{a}/export", params={"format": "x"}, headers=h).status_code == 422
    assert gw.client.get("/v1/calibrations/cell1:v99", headers=h).status_code == 404
    assert gw.client.get("/v1/calibrations/garbage", headers=h).status_code == 404
    doc = gw.client.get(f"/v1/calibrations/{a}/document", headers=h).json()
    assert doc["schema_id"] == "grindcell.calibration-result/1" and doc["acceptance"] is not None


def test_report_page(calibrated: tuple[Gateway, list[dict[str, Any]]]) -> None:
    gw, jobs = calibrated
    r = gw.client.get(jobs[0]["report"], headers=gw.headers("read"))
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    for anchor in ("plot-centres", "plot-residuals", "plot-histogram", "plot-correlation", "paper-table"):
        assert f'id="{anchor}"' in r.text
    assert r.text.count("<svg") >= 4 and "data-verdict" in r.text


def test_report_and_comparison_are_computed_once_per_content(
    calibrated: tuple[Gateway, list[dict[str, Any]]],
) -> None:
    gw, jobs = calibrated
    h = gw.headers("read")
    computed = gw.client.app.state.computed  # type: ignore[attr-defined]
    first = gw.client.get(jobs[1]["report"], headers=h)
    after_first = computed.computed
    again = [gw.client.get(jobs[1]["report"], headers=h) for _ in range(3)]
    assert computed.computed == after_first, "the report was computed again for the same content"
    assert all(r.status_code == 200 and r.text == first.text for r in again)
    other = gw.client.get(jobs[0]["report"], headers=h)  # another calibration: its own page
    assert other.text != first.text and jobs[0]["result"]["id"] in other.text

    a, b = (j["result"]["id"] for j in jobs)
    params = {"other": a, "poses": 40, "seed": 3}
    one = gw.client.get(f"/v1/calibrations/{b}/compare", params=params, headers=h).json()
    n = computed.computed
    two = gw.client.get(f"/v1/calibrations/{b}/compare", params=params, headers=h).json()
    assert two == one and computed.computed == n and one["a"] == a and one["b"] == b
    swapped = gw.client.get(f"/v1/calibrations/{a}/compare", params={**params, "other": b}, headers=h).json()
    assert (swapped["a"], swapped["b"]) == (b, a) and computed.computed == n + 1


def test_compare_over_the_work_budget_is_refused_before_any_work(
    calibrated: tuple[Gateway, list[dict[str, Any]]], monkeypatch: pytest.MonkeyPatch
) -> None:
    from services.gateway.routes import calibrations

    gw, jobs = calibrated
    a, b = (j["result"]["id"] for j in jobs)

    def no_work(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("compare_results ran for a refused request")

    monkeypatch.setattr(calibrations, "compare_results", no_work)
    params = {"other": a, "poses": calibrations.COMPARE_MAX_POSES + 1}
    r = gw.client.get(f"/v1/calibrations/{b}/compare", params=params, headers=gw.headers("read"))
    assert r.status_code == 422 and r.headers["content-type"].startswith("application/problem+json")
    assert "poses" in r.text and str(calibrations.COMPARE_MAX_POSES) in r.text


def test_metrics_health_and_cell(calibrated: tuple[Gateway, list[dict[str, Any]]]) -> None:
    gw, _ = calibrated
    assert gw.client.get("/healthz").json() == {"status": "ok"}
    ready = gw.client.get("/readyz")
    assert ready.status_code == 200 and ready.json()["checks"]["calibration_solver"] == "ok"
    m = gw.client.get("/metrics").text
    assert 'grindcell_jobs{status="succeeded"} 2.0' in m and "grindcell_http_request_seconds_bucket" in m
    svc = gw.client.get("/v1/cells/cell1/services", headers=gw.headers("read")).json()
    assert "calibration_solver" in svc["present"] and svc["missing"] == []
    state = gw.client.get("/v1/cells/cell1/robot/state", headers=gw.headers("read"))
    assert state.status_code == 200 and len(state.json()["q"]) == 6
