"""The gateway on PostgreSQL (opt-in: ``GRINDCELL_PG_TEST=1``): a throwaway cluster made with
``initdb`` and started with ``pg_ctl`` in a temporary folder, the Alembic migrations run on it,
and a calibration job created and read through the gateway's database layer and its REST API.

Needs the PostgreSQL server programs (``apt-get install -y postgresql``: ``initdb``/``pg_ctl`` on
PATH or under ``/usr/lib/postgresql/<version>/bin``) and the ``postgres`` extra (``psycopg``).
As root, the cluster runs as the ``postgres`` user (``initdb`` refuses root).
"""

from __future__ import annotations

import importlib.util
import os
import pwd
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from services.cell.ports import free_base_port

ENABLED = os.environ.get("GRINDCELL_PG_TEST") == "1"
pytestmark = pytest.mark.skipif(not ENABLED, reason="opt-in: set GRINDCELL_PG_TEST=1 (needs PostgreSQL)")
#: The gateway tests' fake bus (the solver's real job function in-process).
GATEWAY_TESTS = Path(__file__).resolve().parents[1] / "gateway"
ADMIN_KEY = "gck_pg-test-admin-key-0123456789abcdef"
PLAN = 12
JOB = {"job_order": "WO-PG", "equipment": "CELL-03", "blade_serial": "B-9", "plan": PLAN, "seed": 5}


def _program(name: str) -> str:
    found = shutil.which(name) or next(
        (str(p) for p in sorted(Path("/usr/lib/postgresql").glob(f"*/bin/{name}"), reverse=True)), None
    )
    if found is None:
        pytest.fail(f"GRINDCELL_PG_TEST=1 but {name} is not installed (apt-get install -y postgresql)")
    return found


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """A PostgreSQL cluster on a free loopback port, trust authentication; yields its base URL."""
    if importlib.util.find_spec("psycopg") is None:
        pytest.fail("GRINDCELL_PG_TEST=1 but psycopg is not installed (pip install -e '.[postgres]')")
    initdb, pg_ctl = _program("initdb"), _program("pg_ctl")
    root = Path(tempfile.mkdtemp(prefix="grindcell-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:
        owner = pwd.getpwnam("postgres")
        os.chown(root, owner.pw_uid, owner.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    data, port = root / "data", free_base_port(1)
    options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1 -c fsync=off"

    def run(*argv: str) -> None:
        done = subprocess.run([*as_user, *argv], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, f"{argv[0]} failed:\n{done.stdout}\n{done.stderr}"

    run(initdb, "-D", str(data), "-U", "grindcell", "-A", "trust", "-E", "UTF8", "--no-sync")
    run(pg_ctl, "-D", str(data), "-o", options, "-l", str(root / "server.log"), "-w", "-t", "60", "start")
    try:
        yield f"postgresql+psycopg://grindcell@127.0.0.1:{port}"
    finally:
        run(pg_ctl, "-D", str(data), "-m", "fast", "-w", "stop")
        shutil.rmtree(root, ignore_errors=True)


@pytest.fixture
def database_url(cluster: str) -> str:
    """A new, empty database of the cluster."""
    import psycopg

    name = f"g_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(cluster.replace("+psycopg", "") + "/postgres", autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return f"{cluster}/{name}"


def test_migrations_run_and_match_the_models_on_postgresql(database_url: str) -> None:
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext
    from sqlalchemy import text

    from services.gateway.db import Base, CalibrationJob, Database
    from services.gateway.db.models import utcnow

    db = Database(database_url)
    assert db.engine.dialect.name == "postgresql" and db.engine.dialect.driver == "psycopg"
    with db.engine.connect() as conn:
        assert compare_metadata(MigrationContext.configure(conn), Base.metadata) == []
        head = conn.execute(text("SELECT version_num FROM alembic_version")).scalar()
    with db.session() as s:
        s.add(
            CalibrationJob(
                id="job-pg", cell_id="cell1", status="queued", job_order="o", equipment="e", request={"n": 1}
            )
        )
    db.dispose()
    # A restart: the migrations find the schema at head and the row is there, zone and JSON kept.
    again = Database(database_url)
    with again.session() as s:
        job = s.query(CalibrationJob).one()
        assert (job.id, job.request) == ("job-pg", {"n": 1})
        assert job.created_at.tzinfo is not None and abs((utcnow() - job.created_at).total_seconds()) < 60
        assert s.execute(text("SELECT version_num FROM alembic_version")).scalar() == head
    again.dispose()


def _fake_bus(archive: Path) -> Any:
    """The gateway tests' :class:`FakeBus` (the solver's real job function, in-process)."""
    sys.path.insert(0, str(GATEWAY_TESTS))
    try:
        from fake_bus import FakeBus
    finally:
        sys.path.remove(str(GATEWAY_TESTS))
    return FakeBus(archive)


@contextmanager
def _gateway(settings: Any, archive: Path) -> Iterator[tuple[Any, dict[str, str]]]:
    from fastapi.testclient import TestClient

    from services.gateway.app import create_app

    bus = _fake_bus(archive)
    with TestClient(create_app(settings, lambda _: bus)) as client:
        yield client, {"X-API-Key": ADMIN_KEY}


def test_a_job_through_the_gateway_on_postgresql(database_url: str, tmp_path: Path) -> None:
    from services.gateway.settings import GatewaySettings

    settings = GatewaySettings(
        gateway_data_dir=tmp_path / "gw",
        gateway_database_url=database_url,
        gateway_bootstrap_key=ADMIN_KEY,
        gateway_dispatch_interval_s=0.05,
        gateway_recovery_wait_s=0.2,
        gateway_kfold=4,
    )
    with _gateway(settings, tmp_path / "runs") as (client, key):
        posted = client.post("/v1/calibration-jobs", json=JOB, headers=key)
        assert posted.status_code == 202, posted.text
        href = posted.json()["href"]
        deadline = time.monotonic() + 120
        while (job := client.get(href, headers=key).json())["status"] not in ("succeeded", "failed"):
            assert time.monotonic() < deadline, f"the job did not finish: {job}"
            time.sleep(0.1)
        assert job["status"] == "succeeded", job["error"]
        observations = client.get(f"{href}/observations", headers=key).json()["items"]
        assert [o["pose_index"] for o in observations] == list(range(PLAN))
    assert not list((tmp_path / "gw").glob("*.sqlite3")), "the gateway must not fall back to SQLite"
    # A restart on the same database: the job and its result are still there.
    with _gateway(settings, tmp_path / "runs") as (client, key):
        again = client.get(href, headers=key).json()
        assert again["status"] == "succeeded" and again["result"] == job["result"]
