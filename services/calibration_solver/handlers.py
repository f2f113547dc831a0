"""A calibration job as plain functions: poses → move → settle → read → scan → fit → … → solve.

The cell is reached through a :class:`CellPort` (the bus in production, fakes in tests); every
pose and the end are reported through ``publish``. The solve is libcal's two-stage
``calibrate_from_scans`` on the robot's reported joint readings and the clouds as received, so it
equals the in-process call on the archived run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from libcal import CellModel, FloatArray, MeasurementVolume
from libcal.fitting import SphereAcceptance, fit_sphere
from libcal.identification import calibrate_from_scans
from libcal.planning import CellSetup, plan_poses
from schemas.bus import BusMessage
from schemas.calibration import CalibrationDataset
from schemas.jobs import JobState, ProgressEvent, ResultEvent, StartCalibration
from schemas.motion import RobotState
from services.bus import BusError
from services.cell.port import CellPort
from services.io import (
    check_plausible,
    default_ids,
    fit_check_record,
    result_to_document,
    robot_to_spec,
    save_document,
)
from services.io._cell import pose_to_spec
from services.workflows import DEFAULT_REPEATABILITY, judge_fit, scan_centre_cov


class JobStopped(Exception):  # noqa: N818
    """The job was cancelled or aborted (an adapter left the bus); the message says why."""

    def __init__(self, reason: str, state: JobState) -> None:
        super().__init__(reason)
        self.state = state


@dataclass
class JobControl:
    """How a running job learns it must stop: set by a cancel command or a lost adapter."""

    reason: str | None = None
    state: JobState = "cancelled"

    def stop(self, reason: str, state: JobState) -> None:
        """Ask the job to stop (the first reason wins)."""
        if self.reason is None:
            self.reason, self.state = reason, state

    def check(self) -> None:
        """Raise :class:`JobStopped` if asked to stop."""
        if self.reason is not None:
            raise JobStopped(self.reason, self.state)


def job_poses(job: StartCalibration, prior: CellModel, setup: CellSetup | None = None) -> FloatArray:
    """The joint targets ``(N, n)`` rad of ``job``: given, or planned with seed ``job.seed`` in the
    set-up's volume among its obstacles (default: the default volume, no obstacles)."""
    if job.poses is not None:
        q = np.array(job.poses, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != prior.robot.n_joints:
            n = prior.robot.n_joints
            raise ValueError(f"poses: expected (N, {n}) joint targets, got shape {q.shape}")
        return q
    assert job.plan is not None  # the message validator guarantees one of them
    if setup is None:
        return plan_poses(prior, MeasurementVolume(), job.plan, np.random.default_rng(job.seed)).q
    return plan_poses(
        prior,
        setup.volume,
        job.plan,
        np.random.default_rng(job.seed),
        obstacles=setup.obstacles,
        link_radius=setup.link_radius,
    ).q


def archive_run(
    folder: Path, job: StartCalibration, prior: CellModel, states: list[RobotState], clouds: list[np.ndarray]
) -> tuple[Path, str]:
    """Write the run as a calibration dataset (``dataset.json`` + ``clouds/<id>.npy``).

    Returns the dataset's path and canonical SHA-256.
    """
    ids = default_ids("p", len(states))
    (folder / "clouds").mkdir(parents=True, exist_ok=True)
    for name, cloud in zip(ids, clouds, strict=True):
        np.save(folder / "clouds" / f"{name}.npy", cloud, allow_pickle=False)
    doc = CalibrationDataset(
        robot=robot_to_spec(prior.robot),
        observations=tuple(
            {"id": name, "q": s.q, "T_B_E": s.T_B_E, "cloud": f"clouds/{name}.npy"}  # type: ignore[misc]
            for name, s in zip(ids, states, strict=True)
        ),
        prior=pose_to_spec(prior),
        metadata={"job_id": job.job_id, "seed": job.seed, "source": "calibration_solver"},
    )
    path = folder / "dataset.json"
    return path, save_document(path, doc)


def _progress(job_id: str, state: JobState, n: int, **fields: object) -> ProgressEvent:
    return ProgressEvent.model_validate(
        {"job_id": job_id, "state": state, "n_poses": n, "stamp": datetime.now(UTC), **fields}
    )


def run_job(
    job: StartCalibration,
    cell: CellPort,
    prior: CellModel,
    archive: Path,
    publish: Callable[[BusMessage], None],
    control: JobControl,
    setup: CellSetup | None = None,
    acceptance: SphereAcceptance | None = None,
) -> ResultEvent:
    """Run ``job`` to its end and return the result event (also published).

    ``setup`` (the cell's volume and obstacles) is where planned poses are planned;
    ``acceptance`` the scans' acceptance rule (None: libcal's default).

    Failures (a refused move, a lost or silent adapter, joint readings the robot cannot have —
    :func:`services.io.check_plausible` —, too few accepted scans) end the job with state
    ``failed`` and the reason; a cancel with ``cancelled``. Nothing raises. A fit not to be
    believed (:func:`services.workflows.judge_fit`) is returned with its NO-GO and reasons in the
    result's ``fit_check``: the gateway stores it, names the reasons and refuses to activate it
    unless forced.
    """
    n = 0
    try:
        if job.plan is not None:
            publish(_progress(job.job_id, "planning", job.plan, message="planning poses"))
        q = job_poses(job, prior, setup)
        n = len(q)
        states: list[RobotState] = []
        clouds: list[np.ndarray] = []
        for j, target in enumerate(q):
            control.check()
            cell.move(target)
            time.sleep(job.settle_s)
            control.check()
            states.append(cell.state())
            clouds.append(cell.scan(job.pitch_scale))
            fields: dict[str, object] = {"pose_index": j, "n_points": len(clouds[-1])}
            try:
                fit = fit_sphere(clouds[-1], np.random.default_rng([job.seed, j]))
                fields["centre_S"] = tuple(float(c) for c in fit.centre)
            except ValueError as exc:
                fields["message"] = f"sphere fit failed: {exc}"
            publish(_progress(job.job_id, "measuring", n, **fields))
        control.check()
        publish(_progress(job.job_id, "solving", n, message="calibrating from the scans"))
        path, digest = archive_run(archive / job.job_id, job, prior, states, clouds)
        q_read = np.array([s.q for s in states])
        ids = default_ids("p", n)
        check_plausible(prior.robot, q_read, None, [repr(i) for i in ids])
        cal = calibrate_from_scans(
            q_read,
            clouds,
            prior,
            np.random.default_rng(job.seed),
            repeatability=DEFAULT_REPEATABILITY,
            acceptance=acceptance,
        )
        verdict = judge_fit(cal.result, scan_centre_cov(cal.scans, DEFAULT_REPEATABILITY))
        check = fit_check_record(verdict.reasons, verdict.consistency, verdict.noise)
        used = [ids[i] for i in np.flatnonzero(cal.accepted)]
        doc = result_to_document(cal.result, used, digest, fit_check=check)
        event = ResultEvent(
            job_id=job.job_id, state="succeeded", result=doc, dataset=str(path), stamp=datetime.now(UTC)
        )
    except JobStopped as exc:
        event = ResultEvent(job_id=job.job_id, state=exc.state, error=str(exc), stamp=datetime.now(UTC))  # type: ignore[arg-type]
    except (BusError, ValueError) as exc:
        # A stop request cancels pending requests: report why the job was stopped, not the symptom.
        state = control.state if control.reason is not None else "failed"
        reason = control.reason or str(exc)
        event = ResultEvent(job_id=job.job_id, state=state, error=reason, stamp=datetime.now(UTC))  # type: ignore[arg-type]
    publish(_progress(job.job_id, event.state, n, message=event.error or "done"))
    publish(event)
    return event
