"""After a calibration job over Zenoh: a blade registration and a path transform across the processes.

The path transformer scans the blade through the robot and scanner adapters, registers it on the
job's calibration and plans the path; the same clouds through libcal in-process give the same
numbers to 1e-9 (small_gicp on one thread and a seeded CAD sampling make registration
deterministic). A scan of the blade registered against another blade comes back refused. Check
views: the scanner adapter scans the blade wherever the robot adapter says the robot is, so the
views next to the belt come back from the real processes and refine the clamping as in-process.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests_integration_support import BLADE_MESH, CELL, MODEL_SPACING, joint_targets
from typer.testing import CliRunner

from libcal.blade import raster_path
from libcal.path import default_belt_frame, plan_joint_path, tool_in_base
from libcal.registration import (
    RegistrationSettings,
    local_prior_sigma,
    prepare_model,
    register_locally,
    register_scan,
)
from schemas.calibration import CalibrationResultDocument
from schemas.jobs import StartCalibration
from schemas.path_transform import (
    ActiveCalibration,
    CarriedCalibration,
    CarriedScan,
    PathTransformRequest,
    RasterPath,
    ScanNow,
)
from services.bus import RemoteError
from services.cell.blades import BladeSettings, named_blade
from services.cell.client import JobFollower, submit, transform
from services.cli.main import app
from services.io import cell_from_spec
from services.path_transformer.settings import PathTransformerSettings
from services.store import CalibrationStore
from services.workflows.blade import CheckedClamping, blade_check_views, plan_blade_path

RASTER = RasterPath(strips_per_side=2, spacing=40.0)


def _calibrate(cell) -> CalibrationResultDocument:
    follower = JobFollower(cell.session, cell.topics)
    submit(cell.session, cell.topics, StartCalibration(job_id="cal1", poses=joint_targets(14, 3), seed=5))
    result = follower.wait("cal1", timeout_s=30.0)
    follower.close()
    assert result.state == "succeeded", result.error
    assert result.result is not None
    return result.result


def test_registration_and_path_transform_across_the_processes_equal_libcal(cell) -> None:
    doc = _calibrate(cell)
    request = PathTransformRequest(
        request_id="blade1", blade="nuclear-900", path=RASTER, calibration=CarriedCalibration(document=doc)
    )
    frame = transform(cell.session, cell.topics, request, timeout_s=60.0)
    reply = frame.message
    assert reply.state == "transformed", reply.refusal
    assert reply.scan.source == "scanner" and reply.scan.n_poses == 4
    assert reply.registration.accepted and reply.outputs is not None
    assert reply.outputs.rapid is not None and reply.outputs.rapid.startswith("MODULE GrindPath")

    # In-process: the archived clouds (as they crossed the bus), the same CAD model and settings.
    scan = np.load(reply.scan.archive or "")
    blade = named_blade("nuclear-900", BladeSettings(blade_n_span=BLADE_MESH[0], blade_n_chord=BLADE_MESH[1]))
    model = prepare_model(blade.mesh, np.random.default_rng(0), spacing=MODEL_SPACING)
    calibrated, nominal = cell_from_spec(doc.calibrated), cell_from_spec(doc.prior)
    registration = PathTransformerSettings().registration()
    assert registration == RegistrationSettings(inlier_distance=0.3, num_threads=1)
    local = register_scan(
        model, calibrated, scan["points_S"], scan["pose_index"], scan["q"], settings=registration
    )
    np.testing.assert_allclose(reply.registration.T_E_W, local.T_E_W, rtol=0, atol=1e-9)
    assert abs(reply.registration.fitness - local.fitness) < 1e-12
    path = raster_path(blade.spec, strips_per_side=2, spacing=40.0)
    T_T_B = tool_in_base(default_belt_frame(), calibrated)
    plan = plan_joint_path(calibrated.robot, path, local.T_E_W, T_T_B, nominal=nominal.robot)
    np.testing.assert_allclose(frame.arrays["q"], plan.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame.arrays["T_B_E"], plan.T_B_E, rtol=0, atol=1e-9)
    assert reply.feasible == plan.feasible and len(reply.problems) == len(plan.problems)

    # The same clouds carried in a request, registered against the wrong blade: refused, with why.
    carried = {"points_S": scan["points_S"], "pose_index": scan["pose_index"]}
    wrong = PathTransformRequest(
        request_id="blade2",
        blade="aviation-320",
        scan=CarriedScan(q=scan["q"].tolist()),
        path=RASTER,
        calibration=CarriedCalibration(document=doc),
    )
    refused = transform(cell.session, cell.topics, wrong, timeout_s=60.0, arrays=carried).message
    assert refused.state == "refused" and refused.outputs is None
    assert refused.refusal is not None and "fitness" in refused.refusal

    # The cell's active calibration from the store gives the same registration.
    store = CalibrationStore(cell.store)
    version = store.add(doc, CELL).stored.version
    store.activate(CELL, version, force=True)
    active = PathTransformRequest(
        request_id="blade3",
        blade="nuclear-900",
        scan=CarriedScan(q=scan["q"].tolist()),
        path=RASTER,
        calibration=ActiveCalibration(),
    )
    again = transform(cell.session, cell.topics, active, timeout_s=60.0, arrays=carried).message
    assert again.calibration.startswith(f"store:{CELL}/v{version}")
    np.testing.assert_allclose(again.registration.T_E_W, local.T_E_W, rtol=0, atol=1e-9)


def test_check_views_across_the_processes_refine_the_clamping_as_libcal_does(cell) -> None:
    doc = _calibrate(cell)
    request = PathTransformRequest(
        request_id="checked",
        blade="nuclear-900",
        scan=ScanNow(check_views_per_strip=1),
        path=RASTER,
        calibration=CarriedCalibration(document=doc),
    )
    frame = transform(cell.session, cell.topics, request, timeout_s=90.0)
    reply = frame.message
    assert reply.state == "transformed", reply.refusal
    checks = reply.check_views
    assert checks is not None and checks.n_views == 4  # one on each of the 4 strips
    assert checks.n_accepted == 4, checks.messages
    assert checks.prior_sigma == local_prior_sigma(reply.registration.view_spread)  # none asked for
    taken = np.load(checks.archive or "")
    assert taken["q"].shape == (4, 6) and len(taken["points_S"]) == checks.n_points

    blade = named_blade("nuclear-900", BladeSettings(blade_n_span=BLADE_MESH[0], blade_n_chord=BLADE_MESH[1]))
    model = prepare_model(blade.mesh, np.random.default_rng(0), spacing=MODEL_SPACING)
    calibrated, nominal = cell_from_spec(doc.calibrated), cell_from_spec(doc.prior)
    path = raster_path(blade.spec, strips_per_side=2, spacing=40.0)
    T_E_W = np.array(reply.registration.T_E_W)
    views = blade_check_views(calibrated, nominal, path, T_E_W, per_strip=1)
    np.testing.assert_array_equal(views.waypoint, checks.waypoints)
    local = register_locally(
        model, calibrated, taken["points_S"], taken["pose_index"], taken["q"], T_E_W,
        prior_sigma=checks.prior_sigma, settings=PathTransformerSettings().registration(),
    )  # fmt: skip
    np.testing.assert_allclose(checks.shift, local.shift, rtol=0, atol=1e-9)
    plan = plan_blade_path(calibrated, nominal, path, T_E_W, checked=CheckedClamping(views, local))
    np.testing.assert_allclose(frame.arrays["q"], plan.q, rtol=0, atol=1e-9)


def test_cell_transform_command_asks_for_check_views(cell, tmp_path) -> None:
    doc = _calibrate(cell)
    calibration = tmp_path / "result.json"
    calibration.write_text(doc.model_dump_json(), encoding="utf-8")
    rapid = tmp_path / "GrindPath.mod"
    args = ["cell", "transform", "--calibration", str(calibration), "--strips", "2", "--spacing", "40"]
    args += ["--check-views", "1", "--rapid", str(rapid), "--cell", CELL, "--base-port", str(cell.base_port)]
    args += ["--secrets", str(cell.launcher.credentials.folder)]  # the operator's password of this cell
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    assert "check views: 4 of 4 accepted (1 per strip)" in out.output
    assert "MoveAbsJ" in rapid.read_text(encoding="utf-8")


def test_bad_path_transform_requests_are_rejected_and_the_service_keeps_serving(cell) -> None:
    for payload in (
        b"\x00garbage",
        b'{"schema_id": "grindcell.path-transform-request/1", "request_id": "x"}',
    ):
        replies = list(cell.session.get(cell.topics.path_transform, payload=payload, timeout=5.0))
        assert replies[0].err is not None
        assert b"bad-request" in replies[0].err.payload.to_bytes()
    with pytest.raises(RemoteError, match="no active calibration"):
        transform(cell.session, cell.topics, PathTransformRequest(request_id="n", blade="nuclear-900"), 10.0)
