"""Calibration jobs through the REST API on the solver's real job function (bus faked)."""

from __future__ import annotations

import threading
from pathlib import Path

from fake_bus import FakeBus
from gateway_helpers import Gateway, open_gateway

JOB = {"job_order": "WO-1", "equipment": "CELL-03", "blade_serial": "B-7", "plan": 20, "seed": 3}


def test_job_runs_to_a_stored_calibration(gateway: Gateway) -> None:
    r = gateway.client.post("/v1/calibration-jobs", json=JOB, headers=gateway.headers())
    assert r.status_code == 202
    job = r.json()
    assert r.headers["Location"] == job["href"] and int(r.headers["Retry-After"]) > 0
    assert (job["job_order"], job["equipment"], job["blade_serial"]) == ("WO-1", "CELL-03", "B-7")
    done = gateway.wait_job(job["id"], lambda j: j["status"] in ("succeeded", "failed"))
    assert done["status"] == "succeeded", done["error"]
    assert done["progress"]["poses_done"] == 20 and done["progress"]["fraction"] == 1.0
    assert done["started_at"] and done["finished_at"] and done["error"] is None
    obs = gateway.client.get(f"{job['href']}/observations", headers=gateway.headers("read")).json()["items"]
    assert [o["pose_index"] for o in obs] == list(range(20))
    assert all(o["centre_S"] is not None for o in obs)
    cal = gateway.client.get(done["result"]["href"], headers=gateway.headers("read")).json()
    assert cal["verdict"] is not None and cal["version"] == 1
    assert done["report"] == cal["links"]["report"]


def test_problem_json_for_missing_job_and_bad_body(gateway: Gateway) -> None:
    r = gateway.client.get("/v1/calibration-jobs/nope", headers=gateway.headers("read"))
    assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"
    assert r.json()["status"] == 404 and r.json()["type"].endswith("/not-found")
    r = gateway.client.post("/v1/calibration-jobs", json={**JOB, "extra": 1}, headers=gateway.headers())
    assert r.status_code == 422 and r.headers["content-type"] == "application/problem+json"
    r = gateway.client.post(
        "/v1/calibration-jobs", json={**JOB, "poses": [[0.0] * 6] * 10}, headers=gateway.headers()
    )
    assert r.status_code == 422 and "either poses" in r.json()["detail"]


def test_idempotency_key_same_body_same_job_other_body_refused(gateway: Gateway) -> None:
    h = gateway.headers(**{"Idempotency-Key": "k-1"})
    a = gateway.client.post("/v1/calibration-jobs", json=JOB, headers=h)
    b = gateway.client.post("/v1/calibration-jobs", json=JOB, headers=h)
    assert a.status_code == b.status_code == 202
    assert a.json()["id"] == b.json()["id"] and b.headers["Idempotent-Replayed"] == "true"
    assert b.headers["Location"] == a.headers["Location"]
    c = gateway.client.post("/v1/calibration-jobs", json={**JOB, "seed": 4}, headers=h)
    assert c.status_code == 422 and c.json()["type"].endswith("/idempotency-key-reused")
    page = gateway.client.get("/v1/calibration-jobs", headers=gateway.headers("read")).json()
    assert len(page["items"]) == 1
    # The key is per API key: another caller's same key is a new job.
    other = gateway.client.post(
        "/v1/calibration-jobs", json=JOB, headers=gateway.headers("admin", **{"Idempotency-Key": "k-1"})
    )
    assert other.status_code == 202 and other.json()["id"] != a.json()["id"]


def test_auth_401_and_403(gateway: Gateway) -> None:
    assert gateway.client.get("/v1/calibration-jobs").status_code == 401
    r = gateway.client.get("/v1/calibration-jobs", headers={"X-API-Key": "wrong"})
    assert r.status_code == 401 and "WWW-Authenticate" in r.headers
    r = gateway.client.post("/v1/calibration-jobs", json=JOB, headers=gateway.headers("read"))
    assert r.status_code == 403 and r.json()["required"] == "operate"
    assert gateway.client.get("/v1/api-keys", headers=gateway.headers("operate")).status_code == 403


def test_api_keys_are_stored_hashed_and_revocable(gateway: Gateway) -> None:
    r = gateway.client.post(
        "/v1/api-keys", json={"name": "mes", "scopes": ["read"]}, headers=gateway.headers("admin")
    )
    assert r.status_code == 201
    secret = r.headers["X-Api-Key-Secret"]
    assert gateway.client.get("/v1/calibration-jobs", headers={"X-API-Key": secret}).status_code == 200
    files = gateway.settings.gateway_data_dir.glob("gateway.sqlite3*")
    assert all(secret.encode() not in f.read_bytes() for f in files)
    gateway.client.post(f"/v1/api-keys/{r.json()['id']}/revoke", headers=gateway.headers("admin"))
    assert gateway.client.get("/v1/calibration-jobs", headers={"X-API-Key": secret}).status_code == 401


def test_list_filters_and_cursor_pagination(tmp_path: Path) -> None:
    bus = FakeBus(tmp_path / "runs", alive=[])  # no solver: jobs stay queued
    for gw in open_gateway(tmp_path, bus):
        for i in range(5):
            body = {**JOB, "job_order": f"WO-{i}", "equipment": "A" if i % 2 else "B"}
            assert gw.client.post("/v1/calibration-jobs", json=body, headers=gw.headers()).status_code == 202
        seen, cursor = [], None
        while True:
            params = {"limit": 2, **({"cursor": cursor} if cursor else {})}
            page = gw.client.get("/v1/calibration-jobs", params=params, headers=gw.headers("read")).json()
            seen += [j["job_order"] for j in page["items"]]
            cursor = page["next_cursor"]
            if cursor is None:
                break
        assert seen == [f"WO-{i}" for i in reversed(range(5))]
        only_a = gw.client.get("/v1/calibration-jobs", params={"equipment": "A"}, headers=gw.headers("read"))
        assert [j["job_order"] for j in only_a.json()["items"]] == ["WO-3", "WO-1"]
        queued = gw.client.get(
            "/v1/calibration-jobs", params={"status": "queued"}, headers=gw.headers("read")
        )
        assert len(queued.json()["items"]) == 5
        for params, n in (
            ({"created_after": "2000-01-01T00:00:00Z"}, 5),
            ({"created_before": "2000-01-01T00:00Z"}, 0),
        ):
            page = gw.client.get("/v1/calibration-jobs", params=params, headers=gw.headers("read")).json()
            assert len(page["items"]) == n
        naive = gw.client.get(
            "/v1/calibration-jobs", params={"created_after": "0.5"}, headers=gw.headers("read")
        )
        assert naive.status_code == 422
        bad = gw.client.get("/v1/calibration-jobs", params={"cursor": "zz"}, headers=gw.headers("read"))
        assert bad.status_code == 422 and bad.json()["detail"].startswith("cursor: ")


def test_cancel_queued_and_running(tmp_path: Path) -> None:
    hold = threading.Event()
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", hold=hold)):
        running = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(running["id"], lambda j: j["status"] == "running")
        queued = gw.client.post("/v1/calibration-jobs", json={**JOB, "seed": 9}, headers=gw.headers()).json()
        r = gw.client.post(f"{queued['href']}/cancel", headers=gw.headers())
        assert r.status_code == 202 and r.json()["status"] == "cancelled"
        r = gw.client.post(f"{running['href']}/cancel", headers=gw.headers())
        assert r.status_code == 202 and r.json()["status"] == "cancelling"
        done = gw.wait_job(running["id"], lambda j: j["status"] == "cancelled")
        assert "cancelled" in done["error"]["detail"]
        again = gw.client.post(f"{running['href']}/cancel", headers=gw.headers())
        assert again.status_code == 409


def test_solver_leaving_fails_the_running_job(tmp_path: Path) -> None:
    hold = threading.Event()
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", hold=hold)):
        job = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(job["id"], lambda j: j["status"] == "running")
        gw.bus.leave("calibration_solver")
        done = gw.wait_job(job["id"], lambda j: j["status"] == "failed")
        assert done["error"]["type"].endswith("/solver-lost") and "left the bus" in done["error"]["detail"]


def test_restart_fails_or_resumes_active_jobs(tmp_path: Path) -> None:
    hold = threading.Event()
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", hold=hold)):
        first = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(first["id"], lambda j: j["status"] == "running")
        second = gw.client.post("/v1/calibration-jobs", json={**JOB, "seed": 5}, headers=gw.headers()).json()
    # The gateway stopped with one job running: a restart without the solver fails it with why.
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs2", alive=[])):
        job = gw.client.get(first["href"], headers=gw.headers("read")).json()
        assert job["status"] == "failed" and "not on the bus" in job["error"]["detail"]
        assert gw.client.get(second["href"], headers=gw.headers("read")).json()["status"] == "queued"
    # With a solver present the queued job runs after the restart.
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs3")):
        done = gw.wait_job(second["id"], lambda j: j["status"] in ("succeeded", "failed"))
        assert done["status"] == "succeeded", done["error"]
