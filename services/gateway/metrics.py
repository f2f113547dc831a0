"""Prometheus metrics of one gateway app (its own registry, so several apps can live in a process)."""

from __future__ import annotations

import time
from collections.abc import Awaitable, Callable

from fastapi import FastAPI, Request, Response
from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from sqlalchemy import func, select

from schemas.topics import SERVICES
from services.gateway.cellbus import CellBus
from services.gateway.db import CalibrationJob, Database
from services.gateway.db.models import JOB_STATUSES


class Metrics:
    """HTTP request counters and latency histograms, job and service gauges."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter(
            "grindcell_http_requests", "HTTP requests", ["method", "route", "status"], registry=self.registry
        )
        self.latency = Histogram(
            "grindcell_http_request_seconds",
            "HTTP request latency",
            ["method", "route"],
            buckets=(0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 10.0),
            registry=self.registry,
        )
        self.jobs = Gauge("grindcell_jobs", "Calibration jobs by status", ["status"], registry=self.registry)
        self.services = Gauge(
            "grindcell_service_present",
            "1 if the service's liveliness token is alive",
            ["service"],
            registry=self.registry,
        )

    def refresh(self, db: Database, bus: CellBus) -> None:
        """Update the gauges from the database and the bus."""
        with db.session() as s:
            counts = dict(
                s.execute(select(CalibrationJob.status, func.count()).group_by(CalibrationJob.status)).all()
            )
        for status in JOB_STATUSES:
            self.jobs.labels(status).set(counts.get(status, 0))
        present = set(bus.live_services())
        for service in SERVICES:
            self.services.labels(service).set(1 if service in present else 0)

    def install(self, app: FastAPI) -> None:
        """Count and time every request of ``app`` by its route template."""

        @app.middleware("http")
        async def observe(request: Request, call_next: Callable[[Request], Awaitable[Response]]) -> Response:
            start = time.perf_counter()
            response = await call_next(request)
            route = request.scope.get("route")
            template = getattr(route, "path", "unmatched")
            self.latency.labels(request.method, template).observe(time.perf_counter() - start)
            self.requests.labels(request.method, template, str(response.status_code)).inc()
            return response
