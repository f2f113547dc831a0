"""Calibration-job messages: start and cancel commands, the acknowledgement, progress and result."""

from __future__ import annotations

from typing import Annotated, Final, Literal

from pydantic import (
    AwareDatetime,
    Field,
    FiniteFloat,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    model_validator,
)

from schemas.bus import BusMessage
from schemas.calibration import CalibrationResultDocument
from schemas.geometry import Vector3

START_SCHEMA_ID: Final = "grindcell.calibration-start/1"
CANCEL_SCHEMA_ID: Final = "grindcell.calibration-cancel/1"
ACK_SCHEMA_ID: Final = "grindcell.job-ack/1"
PROGRESS_SCHEMA_ID: Final = "grindcell.job-progress/1"
RESULT_SCHEMA_ID: Final = "grindcell.job-result/1"
QUERY_SCHEMA_ID: Final = "grindcell.calibration-query/1"
STATUS_SCHEMA_ID: Final = "grindcell.job-status/1"

JobState = Literal["accepted", "planning", "measuring", "solving", "succeeded", "failed", "cancelled"]
FinalState = Literal["succeeded", "failed", "cancelled"]
JobId = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")]
#: A per-dispatch secret: the solver signs the job's events with it (HMAC-SHA256, hex).
DispatchToken = Annotated[str, Field(pattern=r"^[0-9a-f]{32,128}$")]
#: Where a job is, as the solver knows it.
SolverJobState = Literal["running", "finished", "unknown"]


class StartCalibration(BusMessage):
    """Run a calibration: at the given joint targets, or at ``plan`` planned poses."""

    schema_id: Literal["grindcell.calibration-start/1"] = START_SCHEMA_ID
    job_id: JobId
    poses: tuple[tuple[FiniteFloat, ...], ...] | None = Field(
        default=None, description="Joint targets (N, n), rad, visited in order."
    )
    plan: NonNegativeInt | None = Field(default=None, description="Plan this many poses instead.")
    seed: int = Field(default=0, description="Seeds the planner and the sphere fits' RANSAC.")
    pitch_scale: PositiveFloat | None = Field(
        default=None, description="Passed to a simulated scanner (coarser scans > 1)."
    )
    settle_s: NonNegativeFloat = Field(default=0.0, description="Wait after each move before scanning, s.")
    token: DispatchToken | None = Field(
        default=None,
        description="Per-dispatch secret of the submitter: the solver signs this job's progress and "
        "result events with it (HMAC-SHA256 of the payload, in the sample's attachment).",
    )

    @model_validator(mode="after")
    def _one_source(self) -> StartCalibration:
        if (self.poses is None) == (self.plan is None):
            raise ValueError("give either poses (joint targets) or plan (a pose count), not both or neither")
        return self


class CancelCalibration(BusMessage):
    """Stop a running job; it ends with state ``cancelled``."""

    schema_id: Literal["grindcell.calibration-cancel/1"] = CANCEL_SCHEMA_ID
    job_id: JobId


class JobAck(BusMessage):
    """The solver's answer to a start or cancel command."""

    schema_id: Literal["grindcell.job-ack/1"] = ACK_SCHEMA_ID
    job_id: str
    state: JobState
    message: str = ""


class ProgressEvent(BusMessage):
    """One step of a job: published after planning and after every measured pose."""

    schema_id: Literal["grindcell.job-progress/1"] = PROGRESS_SCHEMA_ID
    job_id: str
    state: JobState
    pose_index: NonNegativeInt | None = Field(default=None, description="0-based pose just measured.")
    n_poses: NonNegativeInt
    centre_S: Vector3 | None = Field(default=None, description="Fitted sphere centre in {S}, mm.")
    n_points: NonNegativeInt | None = None
    message: str = ""
    stamp: AwareDatetime


class ResultEvent(BusMessage):
    """A finished job: the calibration result, or why there is none."""

    schema_id: Literal["grindcell.job-result/1"] = RESULT_SCHEMA_ID
    job_id: str
    state: FinalState
    result: CalibrationResultDocument | None = None
    error: str | None = Field(default=None, description="Why the job failed or was cancelled.")
    dataset: str | None = Field(
        default=None, description="Where the run's dataset (joint readings, clouds) was archived."
    )
    stamp: AwareDatetime


class QueryCalibration(BusMessage):
    """Ask the solver where a job is: running, finished (with its result), or unknown to it."""

    schema_id: Literal["grindcell.calibration-query/1"] = QUERY_SCHEMA_ID
    job_id: JobId


class JobStatus(BusMessage):
    """The solver's answer to a :class:`QueryCalibration`.

    A finished job carries its :class:`ResultEvent` exactly as published (``result_payload``, the
    JSON bytes as text) and that payload's signature (``result_mac``): the submitter checks it
    with its dispatch token as it checks the published event.
    """

    schema_id: Literal["grindcell.job-status/1"] = STATUS_SCHEMA_ID
    job_id: str
    state: SolverJobState
    result_payload: str | None = Field(default=None, description="The result event as published (JSON).")
    result_mac: str | None = Field(default=None, description="HMAC-SHA256 (hex) of result_payload.")
