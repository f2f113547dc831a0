"""What the gateway believes of a job: only signed events for a job it dispatched and that still
runs, the dataset only from the solver's archive, the job's state re-read from the solver after a
freeze or a restart (never run twice), and a database that is the one it opened."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import pytest
from fake_bus import FakeBus
from gateway_helpers import Gateway, open_gateway, settings_for

from schemas.jobs import ProgressEvent, ResultEvent
from services.bus import encode
from services.bus.signing import Signed, new_token, sign
from services.gateway.cellbus import JobEvent
from services.gateway.guards import IDENTITY_MAX_AGE_S
from services.gateway.startup import StartupError, open_database

JOB = {"job_order": "WO-1", "equipment": "CELL-03", "plan": 20, "seed": 3}
FINAL = ("succeeded", "failed", "cancelled")


def _forge(gw: Gateway, job_id: str, state: str, token: str | None) -> None:
    """Deliver a result event for ``job_id`` as the bus would, signed with ``token`` (None: unsigned)."""
    event = ResultEvent(
        job_id=job_id,
        state=state,
        error="forged",
        dataset="/etc/passwd",
        stamp=datetime.now(UTC),  # type: ignore[arg-type]
    )
    payload = encode(event)
    gw.bus.deliver(JobEvent(event, Signed(payload, None if token is None else sign(token, payload))))


def test_unsigned_or_wrongly_signed_events_change_no_job(tmp_path: Path) -> None:
    hold = threading.Event()
    for gw in open_gateway(tmp_path, FakeBus(tmp_path / "runs", hold=hold)):
        running = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(running["id"], lambda j: j["status"] == "running")
        queued = gw.client.post("/v1/calibration-jobs", json={**JOB, "seed": 4}, headers=gw.headers()).json()
        for job in (running, queued):
            for state in ("failed", "succeeded", "cancelled"):
                _forge(gw, job["id"], state, None)
                _forge(gw, job["id"], state, new_token())
            progress = ProgressEvent(job_id=job["id"], state="measuring", n_poses=99, stamp=datetime.now(UTC))
            gw.bus.deliver(JobEvent(progress, Signed(encode(progress), None)))
        read = gw.headers("read")
        assert gw.client.get(running["href"], headers=read).json()["status"] == "running"
        assert gw.client.get(queued["href"], headers=read).json()["status"] == "queued"
        hold.set()
        first = gw.wait_job(running["id"], lambda j: j["status"] in FINAL, 240.0)
        second = gw.wait_job(queued["id"], lambda j: j["status"] in FINAL, 240.0)
        assert first["status"] == second["status"] == "succeeded", (first["error"], second["error"])
        assert first["progress"]["poses_total"] == second["progress"]["poses_total"] == 20
        assert (first["attempts"], second["attempts"]) == (1, 1)


def test_a_dataset_resolving_outside_the_archive_is_refused(tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    hold = threading.Event()
    bus = FakeBus(tmp_path / "runs", hold=hold, survive_close=True)
    for gw in open_gateway(tmp_path, bus):
        job = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(job["id"], lambda j: j["status"] == "running")
    hold.set()
    bus.wait_job_end()
    # The job's folder replaced by a link out of the archive while the gateway was down.
    folder = bus.archive / job["id"]
    folder.rename(outside / job["id"])
    folder.symlink_to(outside / job["id"])
    for gw in open_gateway(tmp_path, bus):
        end = gw.wait_job(job["id"], lambda j: j["status"] in FINAL, 240.0)
    assert end["status"] == "failed" and "outside the solver's archive" in end["error"]["detail"]


def test_a_gateway_cut_off_while_the_job_ends_completes_it_from_the_solver(tmp_path: Path) -> None:
    hold = threading.Event()
    bus = FakeBus(tmp_path / "runs", hold=hold)
    for gw in open_gateway(tmp_path, bus):
        job = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(job["id"], lambda j: j["status"] == "running")
        bus.cut()  # frozen past the lease: every token gone, the result event lost
        hold.set()
        bus.wait_job_end()
        assert gw.client.get(job["href"], headers=gw.headers("read")).json()["status"] == "running"
        bus.rejoin()
        done = gw.wait_job(job["id"], lambda j: j["status"] in FINAL, 240.0)
        assert done["status"] == "succeeded", done["error"]
        assert done["attempts"] == 1 and done["result"] is not None
        assert len(bus.submitted) == 1


def test_a_job_that_finished_during_a_restart_is_completed_not_run_again(tmp_path: Path) -> None:
    hold = threading.Event()
    bus = FakeBus(tmp_path / "runs", hold=hold, survive_close=True)
    for gw in open_gateway(tmp_path, bus):
        job = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        gw.wait_job(job["id"], lambda j: j["status"] == "running")
    hold.set()  # the gateway is down while the job ends
    bus.wait_job_end()
    for gw in open_gateway(tmp_path, bus):
        done = gw.wait_job(job["id"], lambda j: j["status"] in FINAL, 240.0)
    assert done["status"] == "succeeded", done["error"]
    assert done["attempts"] == 1 and len(bus.submitted) == 1


def test_a_result_event_lost_while_the_solver_stays_is_read_from_the_solver(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    bus = FakeBus(tmp_path / "runs", drop_results=True)
    for gw in open_gateway(tmp_path, bus, gateway_quiet_job_s=1.0):
        job = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers()).json()
        bus.wait_job_end(240.0)  # the solver finished and kept its result; the event never came
        assert "calibration_solver" in bus.alive
        done = gw.wait_job(job["id"], lambda j: j["status"] in FINAL, 60.0)
    assert done["status"] == "succeeded", done["error"]
    assert done["attempts"] == 1 and done["result"] is not None and len(bus.submitted) == 1
    assert f"job {job['id']}: no event for 1 s and the solver says finished" in caplog.text


def test_readyz_notices_the_database_deleted_under_it(gateway: Gateway) -> None:
    assert gateway.client.get("/readyz").json()["checks"]["database"] == "ok"
    for f in gateway.settings.gateway_data_dir.glob("gateway.sqlite3*"):
        f.unlink()
    r = gateway.client.get("/readyz")
    assert r.status_code == 503 and "is gone" in r.json()["checks"]["database"]


def test_a_missing_database_beside_a_previous_gateways_data_refuses_to_start(tmp_path: Path) -> None:
    settings = settings_for(tmp_path)
    (settings.gateway_data_dir / "calibrations" / "cell1").mkdir(parents=True)
    with pytest.raises(
        StartupError, match=r"is missing but the data folder .* holds a previous gateway's calibrations"
    ):
        open_database(settings)
    assert not (settings.gateway_data_dir / "gateway.sqlite3").exists()
    open_database(settings.model_copy(update={"gateway_new_database": True})).dispose()


@pytest.mark.parametrize("damage", ["read-only", "corrupt"])
def test_a_bad_database_stops_the_gateway_with_one_line_and_exit_2(tmp_path: Path, damage: str) -> None:
    if damage == "read-only" and os.geteuid() == 0:
        pytest.skip("root writes a read-only file")
    data = tmp_path / "gw"
    open_database(settings_for(tmp_path)).dispose()
    db = data / "gateway.sqlite3"
    for f in data.glob("gateway.sqlite3-*"):
        f.unlink()
    if damage == "corrupt":
        db.write_bytes(b"this is not an sqlite file" * 100)
    else:
        db.chmod(0o444)
        data.chmod(0o555)
    try:
        env = {**os.environ, "GRINDCELL_GATEWAY_DATA_DIR": str(data), "GRINDCELL_SECRETS_DIR": str(tmp_path)}
        run = subprocess.run(
            [sys.executable, "-m", "services.gateway"], env=env, capture_output=True, text=True, timeout=60
        )
    finally:
        data.chmod(0o755)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("grindcell gateway: database ") and str(db) in lines[0]


def test_writes_are_refused_with_503_naming_the_database_once_it_is_deleted(gateway: Gateway) -> None:
    before = gateway.client.post("/v1/calibration-jobs", json=JOB, headers=gateway.headers())
    assert before.status_code == 202
    db = gateway.settings.gateway_data_dir / "gateway.sqlite3"
    for f in gateway.settings.gateway_data_dir.glob("gateway.sqlite3*"):
        f.unlink()
    time.sleep(IDENTITY_MAX_AGE_S + 0.1)  # the check is remembered for this long
    for path, body in (
        ("/v1/calibration-jobs", {**JOB, "seed": 9}),
        (f"{before.json()['href']}/cancel", None),
        ("/v1/api-keys", {"name": "late", "scopes": ["read"]}),
    ):
        r = gateway.client.post(path, json=body, headers=gateway.headers("admin"))
        assert r.status_code == 503, (path, r.text)
        detail = r.json()["detail"]
        assert detail == f"writes are refused: the database file {db} is gone", detail
    # Without a key the answer is still 401: strangers learn nothing of the database.
    assert gateway.client.post("/v1/calibration-jobs", json=JOB).status_code == 401
