"""Prometheus metrics of one gateway app (its own registry, so several apps can live in a process)."""

from __future__ import annotations

import time

from fastapi import FastAPI
from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram
from sqlalchemy import func, select
from starlette.types import ASGIApp, Message, Receive, Scope, Send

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
        """Count and time every request of ``app`` by its route template (a plain ASGI middleware)."""
        app.add_middleware(_Observe, metrics=self)


class _Observe:
    """ASGI middleware recording each HTTP request's status and latency in :class:`Metrics`."""

    def __init__(self, app: ASGIApp, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        status = [500]

        async def sending(message: Message) -> None:
            if message["type"] == "http.response.start":
                status[0] = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, sending)
        finally:
            route = getattr(scope.get("route"), "path", "unmatched")
            method = scope["method"]
            self.metrics.latency.labels(method, route).observe(time.perf_counter() - start)
            self.metrics.requests.labels(method, route, str(status[0])).inc()
