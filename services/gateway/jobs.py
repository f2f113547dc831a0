"""Calibration jobs between the database and the solver.

Every accepted job is a row before its ``202`` is sent. A dispatcher thread hands the oldest
queued job to the solver when none is active (the solver runs one at a time); the solver's
progress and result events, and its liveliness, update the row. At start, an active job left
by a previous gateway is resumed (handed to the solver again) or, if the solver is absent, failed
with the reason; if the solver still runs it, the gateway simply listens for its events again.

Whatever is done for a job runs in its log context (:func:`job_context`): its id and the
correlation id of the request that submitted it, which the bus forwards with every request.
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from collections.abc import Callable
from contextlib import AbstractContextManager
from datetime import datetime
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from schemas.jobs import ProgressEvent, ResultEvent, StartCalibration
from services.bus import BusError, RemoteError
from services.gateway.cellbus import BusEvent, CellBus, Presence
from services.gateway.db import CalibrationJob, Database, Observation
from services.gateway.db.models import ACTIVE_STATUSES, FINAL_STATUSES, utcnow
from services.gateway.problems import problem
from services.logs import log_context
from services.store import CalibrationStore
from services.workflows.archived import verify_and_store

log = logging.getLogger(__name__)

SOLVER = "calibration_solver"


def new_job_id() -> str:
    """A fresh job id (also the solver's job id)."""
    return f"cj-{uuid.uuid4().hex[:20]}"


def job_problem(job: CalibrationJob, kind: str, detail: str, status: int = 500) -> dict[str, Any]:
    """The problem document recorded on a job that did not succeed."""
    return problem(kind, status, detail, f"/v1/calibration-jobs/{job.id}", job_id=job.id)


def job_context(job: CalibrationJob) -> AbstractContextManager[None]:
    """The log context of work on ``job``: its id and its submitter's correlation id."""
    return log_context(job_id=job.id, correlation_id=job.correlation_id)


def _finish(job: CalibrationJob, status: str, error: dict[str, Any] | None, message: str) -> None:
    now = utcnow()
    job.status, job.error, job.message, job.finished_at, job.updated_at = status, error, message, now, now


def fail(job: CalibrationJob, kind: str, detail: str) -> None:
    """End ``job`` as failed with ``detail`` as the reason."""
    _finish(job, "failed", job_problem(job, kind, detail), detail)


def _touch(job: CalibrationJob, message: str) -> None:
    job.message, job.updated_at = message, utcnow()


def _by_id(s: Session, job_id: str) -> CalibrationJob | None:
    return s.scalar(select(CalibrationJob).where(CalibrationJob.id == job_id))


def _active(s: Session) -> list[CalibrationJob]:
    return list(s.scalars(select(CalibrationJob).where(CalibrationJob.status.in_(ACTIVE_STATUSES))))


class JobEngine:
    """Dispatches queued jobs to the solver and records what the bus reports."""

    def __init__(
        self, db: Database, bus: CellBus, store: CalibrationStore, *, interval_s: float, kfold: int
    ) -> None:
        self.db = db
        self.bus = bus
        self.store = store
        self.interval_s = interval_s
        self.kfold = kfold
        self._stop = threading.Event()
        self._kick = threading.Event()
        self._thread: threading.Thread | None = None
        #: Held while deciding what drives the robot next (a job or a registration).
        self.cell_lock = threading.RLock()
        #: Whether something else holds the cell (set by the registration engine): its reason.
        self.busy: Callable[[Session], str | None] = lambda s: None

    # -- lifecycle -------------------------------------------------------------------------
    def start(self, recovery_wait_s: float) -> None:
        """Listen to the bus, settle jobs left active by a previous gateway, start dispatching."""
        self.bus.listen(self.on_event)
        with self.db.session() as s:
            left_active = bool(_active(s))
        # Only jobs left active need to know whether the solver is there: with none, the gateway
        # does not wait (the wait was 1.5 s of every start without a solver on the bus).
        deadline = time.monotonic() + (recovery_wait_s if left_active else 0.0)
        while SOLVER not in self.bus.live_services() and time.monotonic() < deadline:
            time.sleep(0.05)
        self.recover()
        self._thread = threading.Thread(target=self._loop, name="gateway-dispatch", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop dispatching (jobs stay in the database as they are)."""
        self._stop.set()
        self._kick.set()
        if self._thread is not None:
            self._thread.join(5.0)

    def kick(self) -> None:
        """Dispatch now instead of at the next interval."""
        self._kick.set()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.dispatch()
            except Exception:
                log.exception("dispatch failed")
            self._kick.wait(self.interval_s)
            self._kick.clear()

    # -- recovery and dispatch -------------------------------------------------------------
    def recover(self) -> None:
        """Resume or fail the jobs a previous gateway left running or cancelling."""
        solver_here = SOLVER in self.bus.live_services()
        with self.cell_lock, self.db.session() as s:
            for job in _active(s):
                with job_context(job):
                    self._recover(job, solver_here)

    def _recover(self, job: CalibrationJob, solver_here: bool) -> None:
        if not solver_here:
            log.warning("job %s: active at start and the solver is gone: failed", job.id)
            fail(
                job,
                "solver-lost",
                "the gateway restarted while the job was active and the calibration solver is "
                "not on the bus: the job's outcome is unknown; submit it again",
            )
        elif job.status == "cancelling":
            self._send_cancel(job)
        else:
            self._hand_over(job, resumed=True)

    def dispatch(self) -> None:
        """Hand the oldest queued job to the solver if none is active and the solver is present."""
        if SOLVER not in self.bus.live_services():
            return
        with self.cell_lock, self.db.session() as s:
            if _active(s) or self.busy(s) is not None:
                return
            job = s.scalar(
                select(CalibrationJob).where(CalibrationJob.status == "queued").order_by(CalibrationJob.seq)
            )
            if job is not None:
                with job_context(job):
                    self._hand_over(job, resumed=False)

    def _hand_over(self, job: CalibrationJob, *, resumed: bool) -> None:
        start = StartCalibration.model_validate(job.request)
        try:
            ack = self.bus.submit(start)
        except RemoteError as exc:
            if exc.reply.code == "refused" and resumed:
                # Only the gateway submits jobs, so the one the solver still runs is this one.
                _touch(job, "still running on the solver after a gateway restart")
                return
            if exc.reply.code == "refused":
                _touch(job, f"waiting: the solver refused it for now ({exc.reply.message})")
                return
            fail(job, "solver-refused", f"the solver refused the job: {exc.reply.message}")
            return
        except BusError as exc:
            if resumed:
                fail(job, "solver-lost", f"the gateway restarted and could not reach the solver: {exc}")
            else:
                _touch(job, f"waiting for the calibration solver: {exc}")
            return
        now = utcnow()
        log.info(
            "job %s: handed to the solver (attempt %d%s)", job.id, job.attempts + 1, resumed * ", resumed"
        )
        job.status, job.attempts, job.phase, job.poses_done = "running", job.attempts + 1, ack.state, 0
        job.started_at = job.started_at or now
        _touch(job, "resumed after a gateway restart: measuring again from the first pose" if resumed else "")

    @staticmethod
    def active_job(s: Session) -> CalibrationJob | None:
        """The job the solver holds, if any."""
        active = _active(s)
        return active[0] if active else None

    def _send_cancel(self, job: CalibrationJob) -> None:
        try:
            self.bus.cancel(job.id)
        except RemoteError as exc:
            # The solver does not run it (any more): nothing to wait for.
            _finish(
                job,
                "cancelled",
                job_problem(job, "cancelled", "cancelled by request", 409),
                exc.reply.message,
            )
        except BusError as exc:
            fail(job, "solver-lost", f"cancel could not reach the solver: {exc}")

    def cancel(self, job_id: str) -> CalibrationJob | None:
        """Cancel a queued job at once, or ask the solver to stop an active one."""
        with self.cell_lock, self.db.session() as s:
            job = _by_id(s, job_id)
            if job is None or job.status in FINAL_STATUSES or job.status == "cancelling":
                return job
            if job.status == "queued":
                _finish(
                    job, "cancelled", job_problem(job, "cancelled", "cancelled by request", 409), "cancelled"
                )
                return job
            job.status = "cancelling"
            _touch(job, "cancel requested")
            with job_context(job):
                self._send_cancel(job)
            return job

    # -- bus events ------------------------------------------------------------------------
    def on_event(self, event: BusEvent) -> None:
        """Record one bus event (called in order from one thread)."""
        if isinstance(event, Presence):
            if event.service == SOLVER and not event.alive:
                self._solver_lost()
            elif event.service == SOLVER:
                self.kick()
        elif isinstance(event, ProgressEvent):
            self._progress(event)
        else:
            self._result(event)

    def _solver_lost(self) -> None:
        with self.cell_lock, self.db.session() as s:
            for job in _active(s):
                with job_context(job):
                    log.warning("job %s: the solver left the bus: failed", job.id)
                    fail(
                        job, "solver-lost", "the calibration solver left the bus (killed, crashed or frozen)"
                    )

    def _progress(self, event: ProgressEvent) -> None:
        with self.db.session() as s:
            job = _by_id(s, event.job_id)
            if job is None or job.status in FINAL_STATUSES:
                return
            job.phase, job.poses_total = event.state, event.n_poses
            _touch(job, event.message)
            if event.pose_index is not None:
                job.poses_done = event.pose_index + 1
                centre = event.centre_S or (None, None, None)
                s.add(
                    Observation(
                        job_seq=job.seq,
                        attempt=job.attempts,
                        pose_index=event.pose_index,
                        centre_x=centre[0],
                        centre_y=centre[1],
                        centre_z=centre[2],
                        n_points=event.n_points,
                        message=event.message,
                        stamp=event.stamp,
                    )
                )

    def _result(self, event: ResultEvent) -> None:
        with self.db.session() as s:
            job = _by_id(s, event.job_id)
            if job is None or job.status in FINAL_STATUSES:
                return
            context = job_context(job)
            job.dataset = event.dataset
            if event.state == "cancelled":
                detail = event.error or "cancelled"
                _finish(job, "cancelled", job_problem(job, "cancelled", detail, 409), detail)
                return
            if event.state == "failed" or event.result is None:
                fail(job, "calibration-failed", event.error or "the solver returned no result")
                return
            _touch(job, "verifying the result (k-fold) and storing it")
            cell_id = job.cell_id
        with context:
            self._store(event.job_id, cell_id, event, event.stamp)

    def _store(self, job_id: str, cell_id: str, event: ResultEvent, stamp: datetime) -> None:
        assert event.result is not None and event.dataset is not None
        try:
            stored, unverified = verify_and_store(
                self.store, cell_id, event.result, Path(event.dataset), self.kfold
            )
        except (ValueError, OSError) as exc:
            with self.db.session() as s:
                job = _by_id(s, job_id)
                if job is not None:
                    fail(job, "verification-failed", f"the result could not be verified or stored: {exc}")
            return
        with self.db.session() as s:
            job = _by_id(s, job_id)
            if job is None:
                return
            job.calibration_cell, job.calibration_version = stored.cell_id, stored.version
            job.poses_done = job.poses_total or job.poses_done
            verdict = unverified or f"verdict {'GO' if stored.accepted else 'NO-GO'}"
            check = stored.document.fit_check
            if check is not None and check.verdict == "no-go":
                verdict += "; fit NO-GO: " + "; ".join(f"{r.name}: {r.message}" for r in check.reasons)
            _finish(job, "succeeded", None, f"stored as version {stored.version}; {verdict}")
        log.info("job %s: succeeded, stored as version %d", job_id, stored.version)
