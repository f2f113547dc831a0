"""Blade registrations between the database and the path transformer.

A registration is a row before its ``202``. One worker thread hands the oldest queued one to the
path transformer when the cell is free (no calibration job active: both drive the robot), with
the blade model, path and calibration carried in the request; the reply's figures are recorded
and its robot targets (RAPID, KUKA KRL .src/.dat, CSV, JSON) stored as content-addressed files.
A registration the gateway was waiting on when it stopped is queued again at start (it scans anew).
Each request carries a fresh secret (:func:`~services.bus.signing.new_token`) the path transformer
signs its reply with: a reply is recorded only if it verifies, for the registration it answers
(same request id) while that one is still running; a forged one (another queryable on the key, in
the development peer mode) is ignored. In the default secure cell the router also lets only the
path transformer serve the key.
"""

from __future__ import annotations

import json
import logging
import uuid
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from schemas.path_transform import (
    CarriedCalibration,
    CarriedPath,
    CarriedScan,
    PathTransformReply,
    PathTransformRequest,
    RasterPath,
    ScanNow,
)
from services.bus import BusError
from services.bus.signing import new_token
from services.gateway.blobs import BlobStore
from services.gateway.cellbus import CellBus
from services.gateway.cellowner import CellOwner
from services.gateway.db import Artifact, Database, Registration
from services.gateway.db.models import utcnow
from services.gateway.problems import ProblemError, problem
from services.gateway.uploads import load_mesh, load_path, load_scan
from services.gateway.worker import Worker
from services.logs import log_context
from services.store import CalibrationStore

log = logging.getLogger(__name__)

TRANSFORMER = "path_transformer"
#: Output format → (field of the reply's outputs, media type).
#: Download format → (media type, file suffix): the robot programs (ABB RAPID, KUKA KRL's .src and
#: .dat) and the targets as CSV and JSON.
OUTPUTS = {
    "rapid": ("text/plain", "mod"),
    "krl-src": ("text/plain", "src"),
    "krl-dat": ("text/plain", "dat"),
    "csv": ("text/csv", "csv"),
    "json": ("application/json", "json"),
}


def new_registration_id() -> str:
    """A fresh registration id."""
    return f"br-{uuid.uuid4().hex[:20]}"


def _artifact(s: Session, kind: str, artifact_id: str) -> Artifact:
    row = s.scalar(select(Artifact).where(Artifact.kind == kind, Artifact.id == artifact_id))
    if row is None:
        raise ProblemError("not-found", 404, f"no {kind} {artifact_id!r}")
    return row


def transform_request(
    reg: Registration, s: Session, store: CalibrationStore, blobs: BlobStore
) -> tuple[PathTransformRequest, dict[str, np.ndarray]]:
    """The path-transformer request of ``reg`` and its frame arrays (mesh, path and scan when uploaded)."""
    body = reg.request
    arrays: dict[str, np.ndarray] = {}
    if body.get("blade_model_id"):
        model = _artifact(s, "blade-model", body["blade_model_id"])
        mesh = load_mesh(blobs.get(model.sha256), model.media_type)
        arrays |= {"mesh_vertices": mesh.vertices, "mesh_faces": mesh.faces.astype(np.int64)}
    path: RasterPath | CarriedPath
    if body.get("path_id"):
        row = _artifact(s, "path", body["path_id"])
        grinding = load_path(blobs.get(row.sha256), row.media_type)
        arrays |= {
            "path_T_W_P": grinding.T_W_P,
            "path_feed": grinding.feed,
            "path_strip": grinding.strip.astype(np.int64),
            "path_side": grinding.side.astype(np.int64),
        }
        path = CarriedPath()
    else:
        path = RasterPath(**(body.get("raster") or {}))
    scan: ScanNow | CarriedScan
    if body.get("scan_source") == "upload":
        row = _artifact(s, "blade-scan", body["scan_id"])
        taken = load_scan(blobs.get(row.sha256), row.media_type)
        arrays |= {"points_S": taken.points_S, "pose_index": taken.pose_index}
        scan = CarriedScan(q=tuple(tuple(float(x) for x in q) for q in taken.q))
    else:
        poses = body.get("scan_poses")
        # Rows stored before the check views have none of their fields: the contract's defaults.
        checks = {f: body[f] for f in ("check_retract", "check_prior_sigma") if body.get(f) is not None}
        scan = ScanNow(
            poses=None if poses is None else tuple(tuple(p) for p in poses),
            views_per_side=body["views_per_side"],
            check_views_per_strip=body.get("check_views_per_strip") or 0,
            **checks,
        )
    doc = store.load(reg.calibration_cell, reg.calibration_version).document
    prior = None
    if body.get("prior_standoff") is not None:  # as grindcell register --prior nominal
        from services.workflows.blade_scan_files import nominal_prior

        prior = nominal_prior(body["prior_standoff"], body.get("prior_rotvec_deg"))
    message = PathTransformRequest(
        request_id=reg.id,
        blade=body.get("blade"),
        scan=scan,
        path=path,
        calibration=CarriedCalibration(document=doc),
        T_E_W_prior=None if prior is None else prior.tolist(),
        rapid_mode=body["rapid_mode"],
        token=new_token(),
    )
    return message, arrays


def outcome_of(reply: PathTransformReply) -> dict[str, Any]:
    """What a reply says, as recorded on the registration (outputs are stored apart)."""
    return reply.model_dump(
        mode="json",
        include={
            "state",
            "refusal",
            "calibration",
            "scan",
            "registration",
            "n_waypoints",
            "branch",
            "feasible",
            "problems",
            "check_views",
        },
    )


class RegistrationEngine(Worker):
    """Runs queued registrations one at a time when the cell is free."""

    def __init__(
        self,
        db: Database,
        bus: CellBus,
        store: CalibrationStore,
        blobs: BlobStore,
        cell: CellOwner,
        interval_s: float,
    ) -> None:
        super().__init__("gateway-registrations", interval_s, join_s=10.0)
        self.db, self.bus, self.store, self.blobs, self.cell = db, bus, store, blobs, cell
        cell.on_release(self.kick)

    def start(self) -> None:
        """Queue again what a previous gateway left running; start the worker."""
        with self.db.session() as s:
            for reg in s.scalars(select(Registration).where(Registration.status == "running")):
                reg.status, reg.message, reg.updated_at = (
                    "queued",
                    "queued again after a gateway restart",
                    utcnow(),
                )
        self.start_loop()

    def step(self) -> None:
        """Run queued registrations while there are any and the cell is free."""
        ran = True
        while ran:
            ran = self.run_next()

    def _claim(self) -> tuple[str, str | None] | None:
        """Mark the oldest queued registration running if the cell is free; its id and correlation id."""
        with self.cell.deciding(), self.db.session() as s:
            if self.cell.holder(s) is not None:
                return None
            reg = s.scalar(
                select(Registration).where(Registration.status == "queued").order_by(Registration.seq)
            )
            if reg is None:
                return None
            now = utcnow()
            reg.status, reg.attempts, reg.started_at, reg.updated_at = "running", reg.attempts + 1, now, now
            checks = reg.request.get("check_views_per_strip") or 0
            reg.message = "scanning, registering" + (", check views" if checks else "") + " and planning"
            return reg.id, reg.correlation_id

    def run_next(self) -> bool:
        """Run one queued registration to its end; False if there was none to run."""
        if TRANSFORMER not in self.bus.live_services():
            return False
        claimed = self._claim()
        if claimed is None:
            return False
        reg_id, correlation_id = claimed
        # The registration's id and its requester's correlation id on every log line of the work,
        # and with the request to the path transformer (the bus forwards them).
        with log_context(job_id=reg_id, correlation_id=correlation_id):
            log.info("registration %s: sent to the path transformer", reg_id)
            self._run(reg_id)
        return True

    def _run(self, reg_id: str) -> None:
        try:
            with self.db.session() as s:
                reg = s.scalar(select(Registration).where(Registration.id == reg_id))
                assert reg is not None
                message, arrays = transform_request(reg, s, self.store, self.blobs)
            reply = self.bus.transform(message, arrays)
        except (BusError, ProblemError, ValueError, OSError) as exc:
            log.warning("registration %s: failed: %s", reg_id, exc)
            self._end(reg_id, "failed", error=("transform-failed", f"{exc}"))
            return
        if reply.request_id != reg_id:
            log.warning("registration %s: ignored a reply for %r", reg_id, reply.request_id)
            self._end(
                reg_id,
                "failed",
                error=("transform-failed", f"the reply answers request {reply.request_id!r}, not this one"),
            )
            return
        outputs = None
        if reply.outputs is not None:
            texts = {
                "rapid": reply.outputs.rapid,
                "krl-src": reply.outputs.krl_src,
                "krl-dat": reply.outputs.krl_dat,
                "csv": reply.outputs.csv,
                "json": json.dumps(reply.outputs.json_data),
            }
            outputs = {fmt: self.blobs.put(text.encode()) for fmt, text in texts.items() if text is not None}
        if reply.state == "refused":
            self._end(
                reg_id,
                "refused",
                outcome_of(reply),
                error=("registration-refused", reply.refusal or "refused"),
            )
        else:
            self._end(reg_id, "succeeded", outcome_of(reply), outputs)
        log.info("registration %s: %s", reg_id, reply.state)

    def _end(
        self,
        reg_id: str,
        status: str,
        outcome: dict[str, Any] | None = None,
        outputs: dict[str, str] | None = None,
        error: tuple[str, str] | None = None,
    ) -> None:
        with self.db.session() as s:
            reg = s.scalar(select(Registration).where(Registration.id == reg_id))
            if reg is None or reg.status != "running":
                log.warning("registration %s: not running any more; its outcome is not recorded", reg_id)
                return
            now = utcnow()
            reg.status, reg.outcome, reg.outputs, reg.finished_at, reg.updated_at = (
                status,
                outcome,
                outputs,
                now,
                now,
            )
            if error is not None:
                kind, detail = error
                reg.error = problem(
                    kind, 422 if status == "refused" else 500, detail, f"/v1/blade-registrations/{reg_id}"
                )
                reg.message = detail
            else:
                reg.message = "transformed"
        self.cell.released()
