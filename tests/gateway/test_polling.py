"""The polled job resource: its fast path answers exactly what the response model would."""

from __future__ import annotations

from pathlib import Path

from fake_bus import FakeBus
from gateway_helpers import open_gateway

from services.gateway.api_models import CalibrationJob
from services.gateway.auth import KeyCache, key_digest

JOB = {"job_order": "WO-P", "equipment": "CELL-03", "blade_serial": "B-1", "plan": 20}


def test_get_answers_like_post_list_and_the_model(tmp_path: Path) -> None:
    """The POST answer, the polled GET, the list item and the model's own JSON are the same document
    (the POST answer used to write UTC as +00:00 and the GET as Z)."""
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", alive=[])):  # no solver: stays queued
        posted = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        got = gw.client.get(posted["href"], headers=gw.headers("read"))
        assert got.status_code == 200 and got.headers["content-type"] == "application/json"
        listed = gw.client.get("/v1/calibration-jobs", headers=gw.headers("read")).json()["items"]
        assert got.json() == posted == listed[0]
        assert got.json() == CalibrationJob.model_validate(got.json()).model_dump(mode="json")
        assert posted["created_at"].endswith("Z")


def test_polling_authenticates_from_memory(tmp_path: Path) -> None:
    """A key is looked up once, then answered from memory; scopes and unknown keys still apply."""
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", alive=[])):
        href = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()["href"]
        cache: KeyCache = gw.client.app.state.keys  # type: ignore[attr-defined]
        cache.clear()
        assert cache.cached(key_digest(gw.keys["read"])) == (False, None)
        assert gw.client.get(href, headers=gw.headers("read")).status_code == 200
        known, principal = cache.cached(key_digest(gw.keys["read"]))
        assert known and principal is not None and principal.scopes == {"read"}
        assert gw.client.post(f"{href}/cancel", headers=gw.headers("read")).status_code == 403
        assert gw.client.get(href, headers={"X-API-Key": "gck_unknown"}).status_code == 401
        assert cache.cached(key_digest("gck_unknown")) == (True, None)


def test_missing_job_is_a_problem(tmp_path: Path) -> None:
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", alive=[])):
        r = gw.client.get("/v1/calibration-jobs/cj-none", headers=gw.headers("read"))
        assert r.status_code == 404 and r.headers["content-type"] == "application/problem+json"
        assert r.json()["instance"] == "/v1/calibration-jobs/cj-none"
