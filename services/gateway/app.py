"""The FastAPI application: state (database, store, blobs, bus, job engine) set up in the lifespan."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager

from fastapi import FastAPI
from starlette.types import ASGIApp

from services.gateway import problems
from services.gateway.auth import KeyCache, register_key
from services.gateway.blobs import BlobStore
from services.gateway.cellbus import CellBus, ZenohCellBus
from services.gateway.cellowner import CellOwner
from services.gateway.computed import ComputedOnce
from services.gateway.db import Database
from services.gateway.guards import ApiKeyFirst, BodyLimit, ErrorGuard, WritesNeedTheDatabase
from services.gateway.jobs import JobEngine
from services.gateway.metrics import Metrics
from services.gateway.offload import Offload
from services.gateway.problems import Problem
from services.gateway.registrations import RegistrationEngine
from services.gateway.routes import (
    artifacts,
    calibrations,
    cell,
    health,
    jobs,
    keys,
    registrations,
    scan_registrations,
)
from services.gateway.settings import GatewaySettings
from services.gateway.startup import open_database
from services.gateway.uploads import prepare_readers
from services.gateway.writer import Writer
from services.logs import CorrelationMiddleware
from services.store import CalibrationStore

DESCRIPTION = """REST API of a grindcell cell for an MES.

Calibration jobs are accepted with `202` and a `Location` to poll; they are stored before the
answer and survive gateway restarts. Every error is an RFC 9457 `application/problem+json`
document. Authenticate with an API key in `X-API-Key` (scopes `read` < `operate` < `admin`):
`401` without a valid key, `403` without the scope. Every POST takes an `Idempotency-Key`.
Units: mm and rad. Send an `X-Correlation-ID` (visible ASCII, up to 128 characters) to find a
request in the cell's logs; every answer carries the id used (yours, or a new one)."""


def zenoh_bus(settings: GatewaySettings) -> CellBus:
    """The production bus of ``settings``."""
    return ZenohCellBus(settings, settings.gateway_transform_timeout_s)


def create_app(
    settings: GatewaySettings, bus_factory: Callable[[GatewaySettings], CellBus] = zenoh_bus
) -> FastAPI:
    """The gateway app for ``settings``; ``bus_factory`` opens the bus (a fake in unit tests)."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        data = settings.gateway_data_dir
        db = open_database(settings)
        data.mkdir(parents=True, exist_ok=True)
        if settings.gateway_bootstrap_key:
            register_key(db, "bootstrap", ["admin"], settings.gateway_bootstrap_key)
        bus = bus_factory(settings)
        store = CalibrationStore(data / "calibrations")
        cell = CellOwner()
        engine = JobEngine(
            db,
            bus,
            store,
            cell,
            interval_s=settings.gateway_dispatch_interval_s,
            kfold=settings.gateway_kfold,
            archive=settings.solver_archive_dir,
            grace_s=settings.gateway_solver_grace_s,
            quiet_s=settings.gateway_quiet_job_s,
        )
        blobs = BlobStore(data / "blobs")
        regs = RegistrationEngine(db, bus, store, blobs, cell, settings.gateway_dispatch_interval_s)
        app.state.db, app.state.bus, app.state.store, app.state.engine = db, bus, store, engine
        app.state.blobs, app.state.registrations, app.state.cell = blobs, regs, cell
        app.state.computed = ComputedOnce(data / "computed")
        offload = app.state.offload = Offload(settings.gateway_cpu_workers)
        warming = asyncio.get_running_loop().create_task(offload.warm(prepare_readers))
        writer = Writer(db)
        app.state.writer = writer
        writer.start()
        engine.start(settings.gateway_recovery_wait_s)
        regs.start()
        try:
            yield
        finally:
            warming.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await warming
            writer.stop()
            regs.stop()
            engine.stop()
            bus.close()
            db.dispose()

    app = FastAPI(
        title="grindcell gateway",
        version="1.0.0",
        description=DESCRIPTION,
        lifespan=lifespan,
        responses={},
    )
    app.state.settings = settings
    app.state.metrics = Metrics()
    app.state.keys = KeyCache()
    problems.install(app)
    app.state.metrics.install(app)
    for module in (jobs, calibrations, registrations, scan_registrations, artifacts, cell, keys, health):
        app.include_router(module.router)
    _register_problem_schema(app)
    _outermost_guards(app, settings)
    return app


def _outermost_guards(app: FastAPI, settings: GatewaySettings) -> None:
    """Run every request in its correlation id's log context, then through the guards of
    :mod:`services.gateway.guards` (errors, API key, the database for writes, body size), outside
    even Starlette's error handler.

    ``add_middleware`` would put :class:`CorrelationMiddleware` inside ``ServerErrorMiddleware``,
    so a 500 would leave without the ``X-Correlation-ID`` header and its log line without the id;
    and the guards must run before routing reads a body.
    """
    build = app.build_middleware_stack

    def stack() -> ASGIApp:
        def db() -> Database:  # opened by the lifespan, after the stack is built
            database: Database = app.state.db
            return database

        writes = WritesNeedTheDatabase(BodyLimit(build(), settings), db)
        guarded = ApiKeyFirst(writes, app.state.keys, db)
        return CorrelationMiddleware(ErrorGuard(guarded))

    app.build_middleware_stack = stack  # type: ignore[method-assign]


def _register_problem_schema(app: FastAPI) -> None:
    """Put :class:`Problem` into the OpenAPI components that the error responses reference."""
    original = app.openapi

    def openapi() -> dict[str, object]:
        if app.openapi_schema is None:
            schema = original()
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            components.setdefault(
                "Problem", Problem.model_json_schema(ref_template="#/components/schemas/{model}")
            )
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
