"""The calibration solver's job thread: its log lines carry the job's and the requester's ids."""

from __future__ import annotations

from typing import Any

import pytest

from schemas.jobs import StartCalibration
from services.calibration_solver import runner
from services.logs import current_context


def test_the_job_thread_carries_the_job_id_and_the_starting_requests_correlation_id(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    seen: dict[str, str] = {}

    def run_job(job: StartCalibration, *args: Any) -> None:
        seen.update(current_context())

    monkeypatch.setattr(runner, "run_job", run_job)
    runner._run_logged(StartCalibration(job_id="j1", plan=12), "mes-7f3a")
    assert seen == {"job_id": "j1", "correlation_id": "mes-7f3a"}
    assert current_context() == {}  # nothing leaks out of the job's context
