"""``/healthz`` (the process answers), ``/readyz`` (database and solver reachable), ``/metrics``."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from sqlalchemy import text

from services.gateway.deps import BusDep, DbDep, MetricsDep
from services.gateway.jobs import SOLVER

router = APIRouter(tags=["health"])


@router.get("/healthz", operation_id="getHealth", summary="Liveness")
async def healthz() -> dict[str, str]:
    """The process is up (answered on the event loop: it stays fast while uploads are parsed)."""
    return {"status": "ok"}


@router.get(
    "/readyz",
    operation_id="getReadiness",
    summary="Readiness",
    responses={503: {"description": "Not ready: the database or the solver is missing."}},
)
def readyz(db: DbDep, bus: BusDep) -> JSONResponse:
    """Ready when the database answers and is the one opened at start (same file, its boot row
    there), and the calibration solver is on the bus."""
    checks: dict[str, Any] = {}
    try:
        with db.session() as s:
            s.execute(text("SELECT 1"))
        checks["database"] = db.identity_problem() or "ok"
    except Exception as exc:
        checks["database"] = f"error: {type(exc).__name__}"
    checks["calibration_solver"] = "ok" if SOLVER in bus.live_services() else "absent"
    ready = all(v == "ok" for v in checks.values())
    return JSONResponse(
        {"status": "ready" if ready else "not-ready", "checks": checks}, 200 if ready else 503
    )


@router.get(
    "/metrics",
    operation_id="getMetrics",
    summary="Prometheus metrics",
    response_class=Response,
    responses={200: {"content": {CONTENT_TYPE_LATEST: {}}}},
)
def metrics(m: MetricsDep, db: DbDep, bus: BusDep) -> Response:
    """Request counts and latencies by route, jobs by status, services present."""
    m.refresh(db, bus)
    return Response(generate_latest(m.registry), media_type=CONTENT_TYPE_LATEST)
