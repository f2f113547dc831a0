"""Calibration jobs between the database and the solver.

Every accepted job is a row before its ``202`` is sent. A dispatcher thread hands the oldest
queued job to the solver when the cell is free (:class:`~services.gateway.cellowner.CellOwner`),
with a fresh secret (the dispatch token, kept on the row) the solver signs the job's events with.
An event is recorded only for a job this gateway dispatched and that is still active, and only if
its signature holds under that token (:meth:`JobEngine.accepts`); the run's dataset is read only
from the job's folder inside the solver's archive, never from a path a message names.

When the solver's token goes, the job is not failed at once: the gateway re-reads its state from
the solver (:class:`~schemas.jobs.QueryCalibration`) until it answers or ``grace_s`` passes while
this gateway has a link to the bus; a gateway cut off itself (frozen, its link dropped) waits for
the bus to come back. "Running": it goes on listening; "finished": the job is completed from the
signed result the solver kept; "unknown" or no answer: failed with the reason. At start, an active
job left by a previous gateway is settled the same way, and one the solver does not know is
handed to it again; with the solver absent it is failed with the reason. A running job that sent
no event for ``quiet_s`` while the solver's token stayed (an event lost: the result would never
come) is asked about the same way (:meth:`JobEngine.check_quiet`): "finished" completes it from
the solver's kept result, "running" leaves it be, "unknown" fails it.

Whatever is done for a job runs in its log context (:func:`job_context`): its id and the
correlation id of the request that submitted it, which the bus forwards with every request.
"""

from __future__ import annotations

import logging
import time
import uuid
from contextlib import AbstractContextManager
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any, Literal

from sqlalchemy import select
from sqlalchemy.orm import Session

from schemas.jobs import JobStatus, ProgressEvent, ResultEvent, StartCalibration
from services.bus import BusError, CodecError, RemoteError, decode
from services.bus.signing import Signed, new_token
from services.gateway.cellbus import BusEvent, CellBus, JobEvent, Presence
from services.gateway.cellowner import CellOwner
from services.gateway.db import CalibrationJob, Database, Observation
from services.gateway.db.models import ACTIVE_STATUSES, FINAL_STATUSES, utcnow
from services.gateway.problems import problem
from services.gateway.worker import Worker
from services.logs import log_context
from services.store import CalibrationStore
from services.workflows.archived import verify_and_store

log = logging.getLogger(__name__)

SOLVER = "calibration_solver"
#: The dataset a solver archives for a job, inside ``<archive>/<job_id>/``.
DATASET = "dataset.json"
#: How often unsettled jobs are asked about while the solver is away, s.
RECONCILE_POLL_S = 0.1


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


def dataset_path(archive: Path, job_id: str) -> Path:
    """The dataset of ``job_id`` in the solver's ``archive``, resolved.

    Raises
    ------
    ValueError
        The resolved path is not inside the archive (a link pointing out of it).
    """
    root = archive.resolve()
    path = (root / job_id / DATASET).resolve()
    if not path.is_relative_to(root):
        raise ValueError(f"dataset: {path} is outside the solver's archive {root}")
    return path


class JobEngine(Worker):
    """Dispatches queued jobs to the solver and records what the bus reports.

    Parameters
    ----------
    archive : the solver's archive folder (its ``GRINDCELL_SOLVER_ARCHIVE_DIR``).
    grace_s : how long a job whose solver left may go unanswered (with the bus reachable), s.
    quiet_s : how long a running job may send no event before the solver is asked about it, s.
    """

    def __init__(
        self,
        db: Database,
        bus: CellBus,
        store: CalibrationStore,
        cell: CellOwner,
        *,
        interval_s: float,
        kfold: int,
        archive: Path,
        grace_s: float,
        quiet_s: float = 60.0,
    ) -> None:
        super().__init__("gateway-dispatch", interval_s, join_s=5.0)
        self.db = db
        self.bus = bus
        self.store = store
        self.cell = cell
        self.kfold = kfold
        self.archive = archive
        self.grace_s = grace_s
        self.quiet_s = quiet_s
        #: When :meth:`check_quiet` looks next (monotonic).
        self._next_quiet_check = 0.0
        #: Jobs whose state must be re-read from the solver → when to give up on it (monotonic).
        self._unsettled: dict[str, float] = {}
        #: Accepted successes waiting to be verified and stored, and those being so (by job id).
        self._pending: dict[str, ResultEvent] = {}
        self._verifying: set[str] = set()
        cell.on_release(self.kick)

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
        self.start_loop()

    def step(self) -> None:
        """Settle the jobs whose solver went away, ask about the quiet ones, then dispatch."""
        self.reconcile()
        self.check_quiet()
        self.dispatch()

    def wait_s(self) -> float:
        return RECONCILE_POLL_S if self._unsettled else self.interval_s

    # -- recovery and dispatch -------------------------------------------------------------
    def recover(self) -> None:
        """Settle the jobs a previous gateway left running or cancelling (see the module docstring)."""
        solver_here = SOLVER in self.bus.live_services()
        with self.cell.deciding(), self.db.session() as s:
            for job in _active(s):
                with job_context(job):
                    self._recover(job, solver_here)
        self._store_pending()

    def _recover(self, job: CalibrationJob, solver_here: bool) -> None:
        if not solver_here:
            log.warning("job %s: active at start and the solver is gone: failed", job.id)
            fail(
                job,
                "solver-lost",
                "the gateway restarted while the job was active and the calibration solver is "
                "not on the bus: the job's outcome is unknown; submit it again",
            )
            return
        try:
            status = self.bus.job_status(job.id)
        except BusError as exc:
            fail(job, "solver-lost", f"the gateway restarted and could not reach the solver: {exc}")
            return
        self._settle(job, status, unknown="resume")

    def _settle(self, job: CalibrationJob, status: JobStatus, unknown: Literal["resume", "fail"]) -> None:
        """Act on what the solver says of ``job`` (its row in the caller's session)."""
        if status.state == "running" and job.status == "cancelling":
            self._send_cancel(job)
        elif status.state == "running":
            _touch(job, "still running on the solver")
        elif status.state == "finished":
            signed = Signed((status.result_payload or "").encode(), status.result_mac)
            try:
                result = decode(signed.payload, (ResultEvent,)).message
            except CodecError as exc:
                fail(job, "solver-lost", f"the solver's kept result of the job is unreadable: {exc}")
                return
            log.info("job %s: finished on the solver while the gateway was away: completing it", job.id)
            self._record(job, JobEvent(result, signed))
        elif unknown == "resume" and job.status == "running":
            self._hand_over(job, resumed=True)
        elif job.status == "cancelling":
            _finish(job, "cancelled", job_problem(job, "cancelled", "cancelled by request", 409), "cancelled")
        else:
            fail(
                job,
                "solver-lost",
                "the calibration solver left the bus and does not know the job any more "
                "(it restarted): the job's outcome is unknown; submit it again",
            )

    def reconcile(self) -> None:
        """Re-read from the solver the state of every job whose solver left the bus."""
        for job_id, deadline in list(self._unsettled.items()):
            try:
                status = self.bus.job_status(job_id)
            except BusError as exc:
                now = time.monotonic()
                if not self.bus.connected():
                    # Cut off ourselves (frozen, link dropped): nothing is known of the solver.
                    self._unsettled[job_id] = max(deadline, now + self.grace_s)
                elif now >= deadline:
                    self._give_up(job_id, exc)
                continue
            with self.cell.deciding(), self.db.session() as s:
                self._unsettled.pop(job_id, None)
                job = _by_id(s, job_id)
                if job is not None and job.status in ACTIVE_STATUSES:
                    with job_context(job):
                        self._settle(job, status, unknown="fail")
            self._store_pending()

    def check_quiet(self) -> None:
        """Ask the solver about every running job that sent no event for :attr:`quiet_s` (looked
        for every ``quiet_s / 2``): one it finished is completed from its kept result."""
        now = time.monotonic()
        if now < self._next_quiet_check:
            return
        self._next_quiet_check = now + self.quiet_s / 2
        since = utcnow() - timedelta(seconds=self.quiet_s)
        with self.db.session() as s:
            quiet = list(
                s.scalars(
                    select(CalibrationJob.id).where(
                        CalibrationJob.status == "running", CalibrationJob.updated_at < since
                    )
                )
            )
        for job_id in quiet:
            if job_id in self._unsettled or job_id in self._verifying:
                continue
            try:
                status = self.bus.job_status(job_id)
            except BusError as exc:
                log.info(
                    "job %s: quiet for %g s and the solver did not answer: %s", job_id, self.quiet_s, exc
                )
                continue
            if status.state == "running":
                continue
            with self.cell.deciding(), self.db.session() as s:
                job = _by_id(s, job_id)
                if job is None or job.status != "running" or job_id in self._verifying:
                    continue  # its result came meanwhile
                with job_context(job):
                    log.warning(
                        "job %s: no event for %g s and the solver says %s: settling it from the solver",
                        job_id,
                        self.quiet_s,
                        status.state,
                    )
                    self._settle(job, status, unknown="fail")
            self._store_pending()

    def _give_up(self, job_id: str, exc: BusError) -> None:
        with self.cell.deciding(), self.db.session() as s:
            self._unsettled.pop(job_id, None)
            job = _by_id(s, job_id)
            if job is None or job.status not in ACTIVE_STATUSES:
                return
            with job_context(job):
                log.warning("job %s: the solver left the bus and did not come back: failed", job.id)
                fail(
                    job,
                    "solver-lost",
                    "the calibration solver left the bus (killed, crashed or frozen) and did not "
                    f"answer for the job within {self.grace_s:g} s: {exc}",
                )
        self.cell.released()

    def dispatch(self) -> None:
        """Hand the oldest queued job to the solver if the cell is free and the solver is present."""
        if SOLVER not in self.bus.live_services():
            return
        with self.cell.deciding(), self.db.session() as s:
            if self.cell.holder(s) is not None:
                return
            job = s.scalar(
                select(CalibrationJob).where(CalibrationJob.status == "queued").order_by(CalibrationJob.seq)
            )
            if job is not None:
                with job_context(job):
                    self._hand_over(job, resumed=False)

    def _hand_over(self, job: CalibrationJob, *, resumed: bool) -> None:
        token = new_token()
        start = StartCalibration.model_validate({**job.request, "token": token})
        try:
            ack = self.bus.submit(start)
        except RemoteError as exc:
            if exc.reply.code == "refused":
                job.status = "queued"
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
        job.dispatch_token = token
        job.started_at = job.started_at or now
        _touch(job, "resumed after a gateway restart: measuring again from the first pose" if resumed else "")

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
        with self.cell.deciding(), self.db.session() as s:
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
        elif isinstance(event.message, ProgressEvent):
            self._progress(event)
        else:
            self._result(event)

    def _solver_lost(self) -> None:
        """Mark the active jobs to be re-read from the solver (:meth:`reconcile`)."""
        deadline = time.monotonic() + self.grace_s
        with self.db.session() as s:
            for job in _active(s):
                with job_context(job):
                    log.warning("job %s: the solver left the bus: re-reading the job's state", job.id)
                    _touch(job, "the calibration solver left the bus: re-reading the job's state from it")
                    self._unsettled.setdefault(job.id, deadline)
        self.kick()

    def accepts(self, job: CalibrationJob | None, event: JobEvent) -> bool:
        """Does ``event`` belong to ``job`` as dispatched: the job is active (the gateway handed it
        to the solver and it has not ended, nor is its result being stored) and the event is
        signed with the dispatch token?"""
        if job is None or job.status not in ACTIVE_STATUSES or job.id in self._verifying:
            log.warning("ignored a %s for job %s: not active", event.message.schema_id, event.message.job_id)
            return False
        if not event.signed.signed_by(job.dispatch_token):
            log.warning(
                "ignored a %s for job %s: not signed with its dispatch token",
                event.message.schema_id,
                event.message.job_id,
            )
            return False
        return True

    def _progress(self, event: JobEvent) -> None:
        progress = event.message
        assert isinstance(progress, ProgressEvent)
        with self.db.session() as s:
            job = _by_id(s, progress.job_id)
            if job is None or not self.accepts(job, event):
                return
            job.phase, job.poses_total = progress.state, progress.n_poses
            _touch(job, progress.message)
            if progress.pose_index is not None:
                job.poses_done = progress.pose_index + 1
                centre = progress.centre_S or (None, None, None)
                s.add(
                    Observation(
                        job_seq=job.seq,
                        attempt=job.attempts,
                        pose_index=progress.pose_index,
                        centre_x=centre[0],
                        centre_y=centre[1],
                        centre_z=centre[2],
                        n_points=progress.n_points,
                        message=progress.message,
                        stamp=progress.stamp,
                    )
                )

    def _result(self, event: JobEvent) -> None:
        with self.cell.deciding(), self.db.session() as s:
            job = _by_id(s, event.message.job_id)
            if job is None:
                return
            self._unsettled.pop(job.id, None)
            with job_context(job):
                self._record(job, event)
        self._store_pending()

    def _record(self, job: CalibrationJob, event: JobEvent) -> None:
        """Record a result event on ``job`` if it :meth:`accepts` it; a success is verified and
        stored after the caller's transaction (:meth:`_after_record`)."""
        result = event.message
        assert isinstance(result, ResultEvent)
        if not self.accepts(job, event):
            return
        if result.state == "cancelled":
            detail = result.error or "cancelled"
            _finish(job, "cancelled", job_problem(job, "cancelled", detail, 409), detail)
            return
        if result.state == "failed" or result.result is None:
            fail(job, "calibration-failed", result.error or "the solver returned no result")
            return
        try:
            dataset = dataset_path(self.archive, job.id)
        except ValueError as exc:
            fail(job, "verification-failed", f"the result could not be verified: {exc}")
            return
        if result.dataset is not None and Path(result.dataset).resolve() != dataset:
            log.warning("job %s: the result names dataset %s; reading %s", job.id, result.dataset, dataset)
        job.dataset = str(dataset)
        _touch(job, "verifying the result (k-fold) and storing it")
        self._verifying.add(job.id)
        self._pending[job.id] = result

    def _store_pending(self) -> None:
        """Verify and store the accepted successes (outside any transaction: it takes seconds),
        then let the other engine look for work."""
        for job_id in list(self._pending):
            result = self._pending.pop(job_id, None)
            if result is None:
                continue
            try:
                with self.db.session() as s:
                    job = _by_id(s, job_id)
                    if job is None:
                        continue
                    cell_id, context = job.cell_id, job_context(job)
                with context:
                    self._store(job_id, cell_id, result, result.stamp)
            finally:
                self._verifying.discard(job_id)
        self.cell.released()

    def _store(self, job_id: str, cell_id: str, event: ResultEvent, stamp: datetime) -> None:
        assert event.result is not None
        try:
            dataset = dataset_path(self.archive, job_id)
            stored, unverified = verify_and_store(self.store, cell_id, event.result, dataset, self.kfold)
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
