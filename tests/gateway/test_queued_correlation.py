"""Queued work keeps the correlation id of the request that queued it: stored with the job or
registration, and in the log context of its dispatch (which the bus forwards to the services)."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from fake_bus import FakeBus
from gateway_helpers import Gateway, open_gateway

from services.logs import current_context

JOB = {"job_order": "WO-C", "equipment": "CELL-03", "plan": 20, "seed": 1}


class _Ids(logging.Handler):
    """Each record's message and the log ids set when it was logged."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.lines: list[tuple[str, dict[str, str]]] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append((record.getMessage(), current_context()))


def test_job_dispatch_and_cancel_carry_the_submitters_id(tmp_path: Path) -> None:
    hold = threading.Event()  # the job stays running until cancelled
    bus = FakeBus(tmp_path / "runs", hold=hold)
    logger, seen = logging.getLogger("services.gateway.jobs"), _Ids()
    level = logger.level
    logger.addHandler(seen)
    logger.setLevel(logging.INFO)
    try:
        for gw in open_gateway(tmp_path, bus):
            _submit_and_cancel(gw, bus, seen)
    finally:
        logger.removeHandler(seen)
        logger.setLevel(level)


def _submit_and_cancel(gw: Gateway, bus: FakeBus, seen: _Ids) -> None:
    """Submit a held job under one id, cancel it under another: the solver hears both under the first."""
    r = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers(**{"X-Correlation-ID": "mes-77"}))
    job = r.json()
    assert r.headers["X-Correlation-ID"] == "mes-77" and job["correlation_id"] == "mes-77"
    gw.wait_job(job["id"], lambda j: j["status"] == "running", 10.0)
    assert ("submit", {"job_id": job["id"], "correlation_id": "mes-77"}) in bus.dispatched
    handed = [ids for message, ids in seen.lines if "handed to the solver" in message]
    assert handed == [{"job_id": job["id"], "correlation_id": "mes-77"}]
    # Cancelled by another request: the solver is told under the submitter's id.
    gw.client.post(f"{job['href']}/cancel", headers=gw.headers(**{"X-Correlation-ID": "other"}))
    assert ("cancel", {"job_id": job["id"], "correlation_id": "mes-77"}) in bus.dispatched
    assert gw.client.get(job["href"], headers=gw.headers("read")).json()["correlation_id"] == "mes-77"


def test_an_id_is_made_when_none_is_sent(tmp_path: Path) -> None:
    bus = FakeBus(tmp_path / "runs", alive=[])
    for gw in open_gateway(tmp_path, bus):
        r = gw.client.post("/v1/calibration-jobs", json=JOB, headers=gw.headers())
        made = r.headers["X-Correlation-ID"]
        assert len(made) == 32 and r.json()["correlation_id"] == made
