"""Key expressions and bus messages: one key builder, tolerant readers, strict versions."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest
from pydantic import ValidationError

from schemas.jobs import CancelCalibration, StartCalibration
from schemas.motion import RobotState
from schemas.path_transform import (
    CheckViewFigures,
    PathTransformReply,
    PathTransformRequest,
    RegistrationFigures,
    ScanNow,
    ScanSummary,
)
from schemas.scan import ScanRequest
from schemas.topics import SERVICES, Topics


def test_keys_of_a_cell() -> None:
    t = Topics("c1")
    assert t.scanner_scan == "cell/c1/scanner/scan"
    assert t.robot_state == "cell/c1/robot/state"
    assert t.robot_move == "cell/c1/robot/move"
    assert t.calibration_job == "cell/c1/calibration/job"
    assert t.calibration_progress == "cell/c1/calibration/progress"
    assert t.calibration_result == "cell/c1/calibration/result"
    assert t.path_transform == "cell/c1/path/transform"
    assert t.alive("robot_adapter") == "cell/c1/alive/robot_adapter"
    assert t.alive_any == "cell/c1/alive/*"
    assert [t.service_of(t.alive(s)) for s in SERVICES] == list(SERVICES)


@pytest.mark.parametrize("bad", ["", "a/b", "*", "$x"])
def test_cell_ids_that_would_break_keys_are_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="cell_id"):
        Topics(bad)


def test_service_of_refuses_other_keys() -> None:
    with pytest.raises(ValueError, match="not a liveliness key"):
        Topics("c1").service_of("cell/c2/alive/robot_adapter")
    with pytest.raises(ValueError, match="unknown"):
        Topics("c1").alive("gateway")  # type: ignore[arg-type]


def test_readers_ignore_unknown_fields_but_not_other_versions() -> None:
    msg = ScanRequest.model_validate_json('{"request_id": "r1", "added_in_v1_1": 3}')
    assert msg.request_id == "r1" and not hasattr(msg, "added_in_v1_1")
    with pytest.raises(ValidationError, match="schema_id"):
        ScanRequest.model_validate({"schema_id": "grindcell.scan-request/2", "request_id": "r1"})


def test_messages_are_frozen_and_validated() -> None:
    eye = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    state = RobotState(q=(0.0,) * 6, T_B_E=eye, stamp=datetime.now(UTC))
    with pytest.raises(ValidationError):
        state.q = (1.0,)
    with pytest.raises(ValidationError, match="proper rotation"):
        RobotState(
            q=(0.0,),
            T_B_E=((2.0, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)),
            stamp=datetime.now(UTC),
        )


def test_a_job_takes_poses_or_a_plan() -> None:
    assert StartCalibration(job_id="j1", plan=12).plan == 12
    assert StartCalibration(job_id="j1", poses=((0.0,) * 6,)).poses is not None
    for kwargs in ({}, {"plan": 3, "poses": ((0.0,) * 6,)}):
        with pytest.raises(ValidationError, match="either poses"):
            StartCalibration(job_id="j1", **kwargs)  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="job_id"):
        CancelCalibration(job_id="bad/id")


def test_check_views_are_off_unless_asked_for_and_bounded() -> None:
    # A request of before the check views still reads, with them off.
    old = PathTransformRequest.model_validate_json(
        '{"request_id": "r", "blade": "nuclear-900", "scan": {"kind": "scanner", "views_per_side": 2}}'
    )
    assert isinstance(old.scan, ScanNow) and old.scan.check_views_per_strip == 0
    assert (old.scan.check_retract, old.scan.check_prior_sigma) == (50.0, None)
    asked = ScanNow(check_views_per_strip=3, check_retract=0.0, check_prior_sigma=0.05)
    request = PathTransformRequest(request_id="r", blade="nuclear-900", scan=asked)
    assert PathTransformRequest.model_validate_json(request.model_dump_json()) == request
    for field, bad in (
        ("check_views_per_strip", -1),
        ("check_views_per_strip", 11),
        ("check_views_per_strip", 1.5),
        ("check_retract", -0.1),
        ("check_retract", float("nan")),
        ("check_prior_sigma", 0.0),
    ):
        with pytest.raises(ValidationError, match=field):
            ScanNow.model_validate({field: bad})


def _reply(**extra: object) -> PathTransformReply:
    eye = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    figures = RegistrationFigures(
        T_E_W=eye, accepted=True, message="ok", fitness=0.9, inlier_rmse=0.03, overlap=0.7,
        condition_number=10.0, covariance=None, candidate_scores=(0.9,), n_points=100, iterations=3,
        timings={},
    )  # fmt: skip
    return PathTransformReply(
        request_id="r",
        state="transformed",
        calibration="inline",
        scan=ScanSummary(source="scanner", n_poses=4, n_points=100),
        registration=figures,
        **extra,  # type: ignore[arg-type]
    )


def test_a_reply_carries_the_check_view_figures_when_taken() -> None:
    assert _reply().check_views is None
    checked = CheckViewFigures(
        n_views=2, n_accepted=1, per_strip=1, retract=50.0, prior_sigma=0.1, waypoints=(3, 9),
        accepted=(True, False), shift=(0.02, None), shift_median=0.02, shift_max=0.02, n_points=5000,
        messages=("view 1: fitness 0.1 of 40 points near the model; global clamping kept",),
    )  # fmt: skip
    reply = _reply(check_views=checked)
    again = PathTransformReply.model_validate_json(reply.model_dump_json())
    assert again == reply and again.check_views is not None and again.check_views.archive is None
    assert again.check_views.shift == (0.02, None)  # a view not accepted has no shift (mm)
    with pytest.raises(ValidationError, match="shift"):
        CheckViewFigures.model_validate({**checked.model_dump(), "shift": (-0.1, None)})
