"""Calibrations: a cell's history and active one; one calibration, activation, comparison, export, report."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from services.gateway.api_models import ActivateRequest, Activation, Calibration, CalibrationList, Comparison
from services.gateway.auth import Principal, require
from services.gateway.computed import digest_key, file_sha256
from services.gateway.db import CalibrationJob
from services.gateway.deps import (
    API,
    ComputedDep,
    DbDep,
    OffloadDep,
    SettingsDep,
    StoreDep,
    calibration_id,
    parse_calibration_id,
)
from services.gateway.idempotency import Created, body_digest, run_once
from services.gateway.problems import ProblemError, problem_responses
from services.io import DocumentError, result_from_document
from services.store import CalibrationStore, StoredCalibration
from services.workflows import EXPORT_FORMATS, ExportFormat, compare_results, export_text
from services.workflows.archived import load_scans, repeatability_of
from services.workflows.report_figures import report_figures

router = APIRouter(prefix=API, tags=["calibrations"])

#: The most workspace poses a comparison samples: ~7 ms of CPU each (2000 took 14.4 s), so at most
#: about 3.5 s for the first request of a pair; more is refused with 422 before any work.
COMPARE_MAX_POSES = 500
#: Versions of the computed answers: a change of what they hold makes new keys.
REPORT_KEY, COMPARE_KEY = "report/1", "compare/1"

_MEDIA = {"dh": "text/csv", "urdf": "application/xml", "json": "application/json"}
_SUFFIX = {"dh": "csv", "urdf": "urdf", "json": "json"}


@dataclass(frozen=True)
class _Calibrations:
    """The calibrations of the cell this gateway serves."""

    cell_id: str
    store: CalibrationStore

    def cell(self, cell_id: str) -> str:
        """``cell_id`` if it is this gateway's cell (else the 404 problem)."""
        if cell_id != self.cell_id:
            served = self.cell_id
            raise ProblemError("not-found", 404, f"this gateway serves cell {served!r}, not {cell_id!r}")
        return cell_id

    def stored(self, cid: str) -> StoredCalibration:
        """The stored calibration of id ``cid`` (404 problem if there is none)."""
        cell, version = parse_calibration_id(cid)
        self.cell(cell)
        try:
            return self.store.load(cell, version)
        except DocumentError as exc:
            raise ProblemError("damaged-calibration", 500, exc.problem) from None
        except ValueError as exc:
            raise ProblemError("not-found", 404, str(exc)) from None

    def active_version(self, cell: str) -> int | None:
        """The version active in ``cell``, if any."""
        activation = self.store.active(cell)
        return None if activation is None else activation.version


def _calibrations(settings: SettingsDep, store: StoreDep) -> _Calibrations:
    return _Calibrations(settings.cell_id, store)


CalibrationsDep = Annotated[_Calibrations, Depends(_calibrations)]


def calibration_out(stored: StoredCalibration, active_version: int | None) -> dict[str, Any]:
    """The JSON representation of a stored calibration."""
    doc = stored.document
    cid = calibration_id(stored.cell_id, stored.version)
    href = f"{API}/calibrations/{cid}"
    verdict = None
    if doc.acceptance is not None:
        verdict = {
            "accepted": doc.acceptance.accepted,
            "failed": [c.name for c in doc.acceptance.checks if not c.passed],
        }
    check = doc.fit_check
    fit_check = None
    if check is not None:
        fit_check = {"verdict": check.verdict, "reasons": [f"{r.name}: {r.message}" for r in check.reasons]}
    return {
        "id": cid,
        "cell_id": stored.cell_id,
        "version": stored.version,
        "sha256": stored.sha256,
        "method": doc.method,
        "created": doc.created.isoformat(),
        "residual_rms_mm": doc.residual_rms,
        "rank": doc.rank,
        "condition_number": doc.condition_number,
        "identified": list(doc.identified),
        "fixed": [f.name for f in doc.fixed],
        "verdict": verdict,
        "fit_check": fit_check,
        "active": stored.version == active_version,
        "links": {
            "self": href,
            "report": f"{href}/report",
            "activate": f"{href}/activate",
            **{f"export_{f}": f"{href}/export?format={f}" for f in EXPORT_FORMATS},
        },
    }


@router.get(
    "/cells/{cell_id}/calibrations",
    operation_id="listCalibrations",
    response_model=CalibrationList,
    summary="A cell's calibration history",
    responses=problem_responses(401, 403, 404),
)
def list_calibrations(
    cell_id: str, cal: CalibrationsDep, _: Annotated[Principal, Depends(require("read"))]
) -> dict[str, Any]:
    """Every stored calibration of the cell by version; unreadable files are listed with why."""
    cell = cal.cell(cell_id)
    active = cal.active_version(cell)
    history = cal.store.history(cell)
    items = [calibration_out(h.stored, active) for h in history if h.stored is not None]
    problems = [f"version {h.version}: {h.problem}" for h in history if h.stored is None]
    return {"items": items, "problems": problems}


@router.get(
    "/cells/{cell_id}/calibrations/active",
    operation_id="getActiveCalibration",
    response_model=Calibration,
    summary="The cell's active calibration",
    responses=problem_responses(401, 403, 404),
)
def get_active(
    cell_id: str, cal: CalibrationsDep, _: Annotated[Principal, Depends(require("read"))]
) -> dict[str, Any]:
    """The calibration the cell uses now (404 if none was activated)."""
    cell = cal.cell(cell_id)
    stored = cal.store.active_calibration(cell)
    if stored is None:
        raise ProblemError("no-active-calibration", 404, f"cell {cell!r} has no active calibration")
    return calibration_out(stored, stored.version)


@router.get(
    "/calibrations/{calibration_id}",
    operation_id="getCalibration",
    response_model=Calibration,
    summary="A stored calibration",
    responses=problem_responses(401, 403, 404),
)
def get_calibration(
    calibration_id: str, cal: CalibrationsDep, _: Annotated[Principal, Depends(require("read"))]
) -> dict[str, Any]:
    """Summary figures, the verdict and links of one calibration."""
    stored = cal.stored(calibration_id)
    return calibration_out(stored, cal.active_version(stored.cell_id))


@router.get(
    "/calibrations/{calibration_id}/document",
    operation_id="getCalibrationDocument",
    summary="The full calibration result document",
    responses={200: {"content": {"application/json": {}}}, **problem_responses(401, 403, 404)},
)
def get_document(
    calibration_id: str, cal: CalibrationsDep, _: Annotated[Principal, Depends(require("read"))]
) -> JSONResponse:
    """The stored ``grindcell.calibration-result/1`` document."""
    return JSONResponse(cal.stored(calibration_id).document.model_dump(mode="json"))


@router.post(
    "/calibrations/{calibration_id}/activate",
    operation_id="activateCalibration",
    response_model=Activation,
    summary="Activate a calibration",
    responses=problem_responses(400, 401, 403, 404, 409, 422),
)
def activate(
    calibration_id: str,
    body: ActivateRequest,
    request: Request,
    principal: Annotated[Principal, Depends(require("operate"))],
    cal: CalibrationsDep,
    db: DbDep,
) -> JSONResponse:
    """Make the calibration the cell's active one. It needs a GO verdict, or ``force`` (admin scope),
    which is recorded; a NO-GO without force is a 409 naming the failed checks."""
    stored = cal.stored(calibration_id)
    if body.force and "admin" not in principal.scopes:
        raise ProblemError("forbidden", 403, "force needs the 'admin' scope", required="admin")

    def create(s: Session) -> Created:
        try:
            done = cal.store.activate(stored.cell_id, stored.version, force=body.force)
        except ValueError as exc:
            raise ProblemError("not-accepted", 409, str(exc)) from None
        a = done.activation
        out = Activation(
            cell_id=a.cell_id,
            version=a.version,
            sequence=a.sequence,
            accepted=a.accepted,
            forced=a.forced,
            previous_version=a.previous_version,
            changed=done.changed,
            activated=a.activated,
        )
        return Created(200, out.model_dump(mode="json"))

    digest = body_digest(f"{calibration_id}\n{body.model_dump_json()}".encode())
    return run_once(request, db, principal, digest, create)


@router.get(
    "/calibrations/{calibration_id}/compare",
    operation_id="compareCalibrations",
    response_model=Comparison,
    summary="Compare two calibrations",
    responses=problem_responses(401, 403, 404, 422),
)
async def compare(
    calibration_id: str,
    cal: CalibrationsDep,
    computed: ComputedDep,
    offload: OffloadDep,
    _: Annotated[Principal, Depends(require("read"))],
    other: Annotated[
        str, Query(description="The calibration to compare against, e.g. cell1:v2.", max_length=100)
    ],
    poses: Annotated[
        int,
        Query(
            ge=10,
            le=COMPARE_MAX_POSES,
            description=f"Workspace poses to sample (at most {COMPARE_MAX_POSES}: the work budget).",
        ),
    ] = 200,
    seed: Annotated[int, Query(ge=0, le=2**31 - 1)] = 0,
) -> dict[str, Any]:
    """Distances between the predicted sphere centres of the two models over workspace poses (mm);
    computed once per pair of calibration contents, poses and seed."""

    def figures(a: StoredCalibration, b: StoredCalibration) -> str:
        comparison, workspace = compare_results(
            result_from_document(a.document)[0], result_from_document(b.document)[0], poses=poses, seed=seed
        )
        f = comparison.predictions
        out = {
            "workspace": workspace,
            "n": f.n,
            "mean_mm": f.mean,
            "rms_mm": f.rms,
            "p95_mm": f.p95,
            "max_mm": f.max,
        }
        return json.dumps(out)

    def answer() -> dict[str, Any]:  # in a worker turn: loading both documents is work too
        a, b = cal.stored(other), cal.stored(calibration_id)
        key = digest_key(COMPARE_KEY, a.sha256, b.sha256, str(poses), str(seed))
        return {"a": other, "b": calibration_id, **json.loads(computed.get(key, lambda: figures(a, b)))}

    return await offload.run(answer)


@router.get(
    "/calibrations/{calibration_id}/export",
    operation_id="exportCalibration",
    summary="Export the calibrated model (DH table CSV, URDF, robot JSON)",
    responses={
        200: {"content": {"text/csv": {}, "application/xml": {}, "application/json": {}}},
        **problem_responses(401, 403, 404, 422),
    },
)
def export(
    calibration_id: str,
    cal: CalibrationsDep,
    _: Annotated[Principal, Depends(require("read"))],
    format: Annotated[
        ExportFormat, Query(description="dh: CSV (mm, rad); urdf: metres; json: robot file.")
    ] = "dh",
) -> PlainTextResponse:
    """The calibrated model as a downloadable file."""
    stored = cal.stored(calibration_id)
    text = export_text(result_from_document(stored.document)[0], stored.document, format)
    name = f"{stored.cell_id}-v{stored.version}.{_SUFFIX[format]}"
    return PlainTextResponse(
        text, media_type=_MEDIA[format], headers={"Content-Disposition": f'attachment; filename="{name}"'}
    )


def _dataset_of(s: Session, stored: StoredCalibration) -> Path | None:
    job = s.scalar(
        select(CalibrationJob).where(
            CalibrationJob.calibration_cell == stored.cell_id,
            CalibrationJob.calibration_version == stored.version,
        )
    )
    return None if job is None or job.dataset is None else Path(job.dataset)


@router.get(
    "/calibrations/{calibration_id}/report",
    operation_id="getCalibrationReport",
    response_class=HTMLResponse,
    summary="The calibration report (HTML)",
    responses={200: {"content": {"text/html": {}}}, **problem_responses(401, 403, 404)},
)
async def report(
    calibration_id: str,
    cal: CalibrationsDep,
    db: DbDep,
    computed: ComputedDep,
    offload: OffloadDep,
    _: Annotated[Principal, Depends(require("read"))],
) -> HTMLResponse:
    """Parameters with σ and reasons, held-out figures and verdict, the paper's metrics before and
    after (from the job's archived scans, when the gateway ran the job), and the plots."""
    title = f"Calibration {calibration_id}"

    def html() -> str:  # in a worker turn: the document, the archive's digest, the first rendering
        stored = cal.stored(calibration_id)
        with db.session() as s:
            dataset = _dataset_of(s, stored)
        if dataset is not None and not dataset.exists():
            dataset = None

        def page() -> str:
            from services.report import render_report  # matplotlib and Jinja: on the first report

            scans = None if dataset is None else load_scans(dataset, repeatability_of(stored.document))
            figures = report_figures(stored.document, scans)  # the estimates: once, in this cache
            return render_report(stored.document, figures, title=title)

        scans_digest = "no-scans" if dataset is None else file_sha256(dataset)
        return computed.get(digest_key(REPORT_KEY, stored.sha256, scans_digest, title), page)

    return HTMLResponse(await offload.run(html))
