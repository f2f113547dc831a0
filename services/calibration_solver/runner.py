"""The bus side of the solver: the cell reached over Zenoh, and one job at a time in a thread.

A job is aborted at once when the robot or scanner adapter's liveliness token goes (killed, or
frozen past the lease): pending requests are cancelled and the job fails with that reason.

Every event of a job is signed with the token its start command carried
(:mod:`services.bus.signing`), and its result is kept in the job's archive folder before it is
published (:mod:`services.calibration_solver.archive`): a :class:`QueryCalibration` is answered
"running", "finished" with that signed result, or "unknown", and a start command for a job that
has finished there is refused (the robot does not repeat a job's moves).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from libcal import CellModel
from schemas.bus import BusMessage
from schemas.jobs import (
    CancelCalibration,
    JobAck,
    JobStatus,
    ProgressEvent,
    QueryCalibration,
    StartCalibration,
)
from schemas.topics import Topics
from services.bus import Frame, Refused, encode, publish
from services.bus.rpc import Reply
from services.bus.signing import Signed, sign
from services.calibration_solver.archive import record_result, recorded_result
from services.calibration_solver.handlers import JobControl, run_job
from services.calibration_solver.settings import SolverSettings
from services.cell.remote import BusCell
from services.logs import current_context, log_context

log = logging.getLogger(__name__)

#: The services a running job depends on.
NEEDED = ("robot_adapter", "scanner_adapter")


def _run_logged(job: StartCalibration, correlation_id: str | None, *args: Any, **kwargs: Any) -> None:
    """:func:`run_job` with every log line of the job's thread (and every request it makes) carrying
    its job id and the correlation id of the request that started it."""
    with log_context(job_id=job.job_id, correlation_id=correlation_id):
        run_job(job, *args, **kwargs)


class JobRunner:
    """Starts, cancels and aborts calibration jobs, one at a time."""

    def __init__(
        self, session: zenoh.Session, topics: Topics, settings: SolverSettings, prior: CellModel
    ) -> None:
        self._session = session
        self._topics = topics
        self._settings = settings
        self._prior = prior
        self._setup = settings.robot_and_setup()[1]
        self._lock = threading.Lock()
        self._job: tuple[str, JobControl, BusCell, threading.Thread] | None = None

    def _publisher(self, job: StartCalibration) -> Callable[[BusMessage], None]:
        """Publish ``job``'s events signed with its token; its result kept in its folder first."""
        folder = self._settings.solver_archive_dir / job.job_id

        def send(message: BusMessage) -> None:
            if isinstance(message, ProgressEvent):
                publish(self._session, self._topics.calibration_progress, message, token=job.token)
                return
            payload = encode(message)
            record_result(folder, Signed(payload, None if job.token is None else sign(job.token, payload)))
            publish(self._session, self._topics.calibration_result, message, token=job.token)

        return send

    def status(self, job_id: str) -> JobStatus:
        """Where ``job_id`` is: running here, finished (its signed result), or unknown."""
        running = self._running()
        if running is not None and running[0] == job_id:
            return JobStatus(job_id=job_id, state="running")
        kept = recorded_result(self._settings.solver_archive_dir / job_id)
        if kept is None:
            return JobStatus(job_id=job_id, state="unknown")
        return JobStatus(
            job_id=job_id, state="finished", result_payload=kept.payload.decode(), result_mac=kept.mac
        )

    def _running(self) -> tuple[str, JobControl, BusCell, threading.Thread] | None:
        job = self._job
        return job if job is not None and job[3].is_alive() else None

    def command(self, frame: Frame[Any]) -> Reply:
        """Handle a start, cancel or status query (the ``calibration/job`` queryable)."""
        msg = frame.message
        with self._lock:
            if isinstance(msg, QueryCalibration):
                return self.status(msg.job_id), {}
            running = self._running()
            if isinstance(msg, CancelCalibration):
                if running is None or running[0] != msg.job_id:
                    raise Refused(f"job {msg.job_id!r} is not running")
                self._stop(running, "cancelled by request", "cancelled")
                return JobAck(job_id=msg.job_id, state="cancelled", message="cancelling"), {}
            if running is not None:
                raise Refused(f"job {running[0]!r} is still running; cancel it or wait")
            job: StartCalibration = msg
            if recorded_result(self._settings.solver_archive_dir / job.job_id) is not None:
                raise Refused(f"job {job.job_id!r} has finished here; query its status for the result")
            control = JobControl()
            cell = BusCell(
                self._session,
                self._topics,
                job.job_id,
                move_timeout_s=self._settings.solver_move_timeout_s,
                state_timeout_s=self._settings.request_timeout_s,
                scan_timeout_s=self._settings.solver_scan_timeout_s,
            )
            archive: Path = self._settings.solver_archive_dir
            thread = threading.Thread(
                target=_run_logged,
                # The thread starts with an empty context: hand it the starting request's ids.
                args=(
                    job,
                    current_context().get("correlation_id"),
                    cell,
                    self._prior,
                    archive,
                    self._publisher(job),
                    control,
                ),
                kwargs={"setup": self._setup, "acceptance": self._settings.acceptance()},
                name=f"job-{job.job_id}",
                daemon=True,
            )
            self._job = (job.job_id, control, cell, thread)
            thread.start()
        return JobAck(job_id=job.job_id, state="accepted"), {}

    @staticmethod
    def _stop(job: tuple[str, JobControl, BusCell, threading.Thread], reason: str, state: Any) -> None:
        job[1].stop(reason, state)
        job[2].cancel.cancel()

    def on_liveliness(self, sample: zenoh.Sample) -> None:
        """Abort the running job when an adapter it needs leaves the bus."""
        if sample.kind != zenoh.SampleKind.DELETE:
            return
        service = self._topics.service_of(str(sample.key_expr))
        with self._lock:
            running = self._running()
            if running is not None and service in NEEDED:
                log.warning("job %s: %s left the bus", running[0], service)
                self._stop(
                    running, f"{service} left the bus (killed, crashed or frozen past the lease)", "failed"
                )

    def shutdown(self, timeout_s: float) -> None:
        """Cancel a running job and wait up to ``timeout_s`` for it to publish its end."""
        with self._lock:
            running = self._running()
            if running is not None:
                self._stop(running, "the solver is shutting down", "cancelled")
        if running is not None:
            running[3].join(timeout_s)
