"""Path-transformer handlers without the bus: registration and path on the calibration, refusals."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import RunFiles
from pydantic import ValidationError

from libcal.blade import Blade, raster_path
from libcal.kinematics import forward_kinematics
from libcal.path import (
    blade_scan_poses,
    default_belt_frame,
    nominal_blade_clamping,
    plan_joint_path,
    tool_in_base,
)
from libcal.registration import (
    RegistrationSettings,
    local_prior_sigma,
    prepare_model,
    register_locally,
    register_scan,
)
from libcal.simulation import BladeScanner, clamp_fixture, clamping_error, random_clamping, scan_blade
from schemas.calibration import CalibrationResultDocument
from schemas.motion import RobotState
from schemas.path_transform import (
    ActiveCalibration,
    CarriedCalibration,
    CarriedPath,
    CarriedScan,
    PathTransformRequest,
    RasterPath,
    ScanNow,
)
from schemas.scan import ScanTarget
from services.bus import Refused
from services.cell.blades import named_blade
from services.io import cell_from_spec, cell_to_spec, load_document, result_with
from services.path_transformer.handlers import ModelCache, PathTransformer
from services.path_transformer.settings import PathTransformerSettings
from services.store import CalibrationStore
from services.workflows import SimulatedRun
from services.workflows.blade import CheckedClamping, blade_check_views, plan_blade_path

SPACING = 1.5
RASTER = RasterPath(strips_per_side=2, spacing=40.0)


@pytest.fixture(scope="module")
def settings(tmp_path_factory: pytest.TempPathFactory) -> PathTransformerSettings:
    root = tmp_path_factory.mktemp("transformer")
    return PathTransformerSettings(
        blade_n_span=60,
        blade_n_chord=40,
        transformer_model_spacing=SPACING,
        transformer_archive_dir=root / "scans",
        data_dir=root / "store",
    )


@pytest.fixture(scope="module")
def blade(settings: PathTransformerSettings) -> Blade:
    return named_blade("nuclear-900", settings)


@pytest.fixture(scope="module")
def doc(run_files: RunFiles, small_run: SimulatedRun) -> CalibrationResultDocument:
    """The run's calibration with its calibrated cell replaced by the truth: registration is then
    exact up to the scanner's noise and the robot's (here absent) scatter."""
    result = load_document(run_files.result, CalibrationResultDocument)
    return result_with(result, calibrated=cell_to_spec(small_run.true))


@pytest.fixture(scope="module")
def clamping() -> np.ndarray:
    return random_clamping(nominal_blade_clamping(), np.random.default_rng(4))


class SimulatedBladeCell:
    """The blade held by the run's true robot, scanned by ray casting (no bus)."""

    def __init__(self, run: SimulatedRun, blade: Blade, T_E_W: np.ndarray) -> None:
        self.run, self.blade, self.T_E_W = run, blade, T_E_W
        self.q = np.zeros(6)
        self.rng = np.random.default_rng(9)
        self.targets: list[ScanTarget] = []

    def move(self, q: np.ndarray) -> RobotState:
        self.q = np.asarray(q, dtype=np.float64)
        return self.state()

    def state(self) -> RobotState:
        T = forward_kinematics(self.run.nominal.robot, self.q[None])[0]
        return RobotState(q=tuple(self.q), T_B_E=T.tolist(), stamp=datetime.now(UTC))

    def scan(self, pitch_scale: float | None, target: ScanTarget = "sphere") -> np.ndarray:
        self.targets.append(target)
        scan = scan_blade(
            self.run.true, self.q[None], self.blade.mesh, self.T_E_W, self.rng,
            scanner=BladeScanner(n_x=200, n_y=120), fixture_E=clamp_fixture(self.blade.spec),
        )  # fmt: skip
        return np.asarray(scan.points_S, dtype=np.float32)


def _transformer(
    settings: PathTransformerSettings, cell: SimulatedBladeCell | None = None
) -> PathTransformer:
    store = CalibrationStore(settings.data_dir or Path("unused"))
    return PathTransformer(settings, store, ModelCache(SPACING, settings.transformer_model_seed), cell)


def test_a_scan_through_the_cell_is_registered_and_the_path_planned_as_libcal_does(
    settings: PathTransformerSettings,
    blade: Blade,
    doc: CalibrationResultDocument,
    small_run: SimulatedRun,
    clamping: np.ndarray,
) -> None:
    cell = SimulatedBladeCell(small_run, blade, clamping)
    request = PathTransformRequest(
        request_id="t/1", blade="nuclear-900", path=RASTER, calibration=CarriedCalibration(document=doc)
    )
    reply, arrays = _transformer(settings, cell).handle(request, {})
    assert cell.targets == ["blade"] * 4
    assert reply.state == "transformed", reply.refusal
    assert reply.scan.source == "scanner" and reply.scan.n_poses == 4
    archived = np.load(reply.scan.archive or "")
    assert archived["points_S"].dtype == np.float32 and len(archived["points_S"]) == reply.scan.n_points
    # The blade's clamping, found on the (perfectly) calibrated cell, is within µm of the truth.
    dt, dr = clamping_error(np.array(reply.registration.T_E_W), clamping)
    assert dt < 0.02 and dr < 1e-4
    # The same clouds through libcal in-process give the same numbers.
    calibrated, nominal = cell_from_spec(doc.calibrated), cell_from_spec(doc.prior)
    model = prepare_model(blade.mesh, np.random.default_rng(0), spacing=SPACING)
    local = register_scan(
        model, calibrated, archived["points_S"], archived["pose_index"], archived["q"],
        settings=RegistrationSettings(inlier_distance=settings.transformer_inlier_distance, num_threads=1),
    )  # fmt: skip
    np.testing.assert_allclose(reply.registration.T_E_W, local.T_E_W, rtol=0, atol=1e-9)
    path = raster_path(blade.spec, strips_per_side=2, spacing=40.0)
    T_T_B = tool_in_base(default_belt_frame(), calibrated)
    plan = plan_joint_path(calibrated.robot, path, local.T_E_W, T_T_B, nominal=nominal.robot)
    np.testing.assert_allclose(arrays["q"], plan.q, rtol=0, atol=1e-9)
    assert reply.n_waypoints == len(path) and reply.feasible == plan.feasible
    assert [p.index for p in reply.problems] == [p.index for p in plan.problems]
    assert reply.outputs is not None
    assert reply.outputs.rapid is not None and reply.outputs.rapid.startswith("MODULE GrindPath")
    assert reply.outputs.krl_src is not None and "$IPO_MODE = #TCP" in reply.outputs.krl_src
    assert reply.outputs.krl_dat is not None and "DECL E6POS XP[" in reply.outputs.krl_dat
    assert len(reply.outputs.csv.splitlines()) == len(path) + 1
    assert len(reply.outputs.json_data["waypoints"]) == len(path)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def calibrated_doc(run_files: RunFiles) -> CalibrationResultDocument:
    """The run's own calibration (30 noisy poses): off the truth by tenths of a millimetre at the
    blade, differently at each pose — what check views are for."""
    return load_document(run_files.result, CalibrationResultDocument)


def test_check_views_refine_the_clamping_next_to_the_path_as_libcal_does(
    settings: PathTransformerSettings,
    blade: Blade,
    calibrated_doc: CalibrationResultDocument,
    small_run: SimulatedRun,
    clamping: np.ndarray,
) -> None:
    carried = CarriedCalibration(document=calibrated_doc)
    plain_cell = SimulatedBladeCell(small_run, blade, clamping)
    off = ScanNow(check_views_per_strip=0, check_retract=10.0)  # 0: off, the other fields unused
    plain = PathTransformRequest(
        request_id="plain", blade="nuclear-900", scan=off, path=RASTER, calibration=carried
    )
    plain_reply, plain_arrays = _transformer(settings, plain_cell).handle(plain, {})
    assert plain_reply.state == "transformed" and plain_reply.check_views is None
    assert plain_cell.targets == ["blade"] * 4

    cell = SimulatedBladeCell(small_run, blade, clamping)
    scan = ScanNow(check_views_per_strip=2, check_retract=40.0)  # the prior's σ from the view spread
    request = PathTransformRequest(
        request_id="checked", blade="nuclear-900", scan=scan, path=RASTER, calibration=carried
    )
    reply, arrays = _transformer(settings, cell).handle(request, {})
    assert reply.state == "transformed", reply.refusal
    checks = reply.check_views
    assert checks is not None
    # Two views on each of the 4 strips, all accepted; the main scan is the plain request's.
    assert checks.per_strip == 2 and checks.retract == 40.0
    assert checks.prior_sigma == local_prior_sigma(reply.registration.view_spread)
    assert checks.n_views == 8 and len(checks.waypoints) == len(checks.accepted) == len(checks.shift) == 8
    assert checks.n_accepted == 8 and all(checks.accepted) and checks.messages == ()
    assert cell.targets == ["blade"] * (4 + 8)
    np.testing.assert_allclose(reply.registration.T_E_W, plain_reply.registration.T_E_W, rtol=0, atol=1e-9)
    assert checks.shift_median is not None and checks.shift_max is not None
    assert 0.0 < checks.shift_median <= checks.shift_max < 1.0
    archive = Path(checks.archive or "")
    assert archive.name == "check_scan.npz" and archive.parent == Path(reply.scan.archive or "").parent
    taken = np.load(archive)
    assert len(taken["points_S"]) == checks.n_points and taken["q"].shape == (8, 6)
    # The targets move with the refined clamping (the views see the calibration's error at the work).
    moved = np.linalg.norm(arrays["T_B_E"][:, :3, 3] - plain_arrays["T_B_E"][:, :3, 3], axis=1)
    assert np.median(moved) > 0.05

    # libcal in-process on the archived check scan gives the same targets.
    calibrated, nominal = cell_from_spec(calibrated_doc.calibrated), cell_from_spec(calibrated_doc.prior)
    path = raster_path(blade.spec, strips_per_side=2, spacing=40.0)
    T_E_W = np.array(reply.registration.T_E_W)
    views = blade_check_views(calibrated, nominal, path, T_E_W, per_strip=2, retract=40.0)
    np.testing.assert_array_equal(views.waypoint, checks.waypoints)
    model = prepare_model(blade.mesh, np.random.default_rng(0), spacing=SPACING)
    local = register_locally(
        model, calibrated, taken["points_S"], taken["pose_index"], taken["q"], T_E_W,
        prior_sigma=checks.prior_sigma, settings=settings.registration(),
    )  # fmt: skip
    np.testing.assert_allclose(checks.shift, local.shift, rtol=0, atol=1e-9)
    plan = plan_blade_path(calibrated, nominal, path, T_E_W, checked=CheckedClamping(views, local))
    np.testing.assert_allclose(arrays["q"], plan.q, rtol=0, atol=1e-9)


def test_check_views_out_of_reach_are_a_refusal_with_the_strip(
    settings: PathTransformerSettings,
    blade: Blade,
    doc: CalibrationResultDocument,
    small_run: SimulatedRun,
    clamping: np.ndarray,
) -> None:
    cell = SimulatedBladeCell(small_run, blade, clamping)
    scan = ScanNow(check_views_per_strip=1, check_retract=5000.0)
    request = PathTransformRequest(
        request_id="far",
        blade="nuclear-900",
        scan=scan,
        path=RASTER,
        calibration=CarriedCalibration(document=doc),
    )
    reply, arrays = _transformer(settings, cell).handle(request, {})
    assert reply.state == "refused" and arrays == {} and reply.outputs is None
    assert reply.refusal is not None and "check views" in reply.refusal and "strip" in reply.refusal
    assert reply.registration.accepted and reply.check_views is None
    assert cell.targets == ["blade"] * 4  # the main scan only: nothing moved towards the belt


class StoppingShortCell(SimulatedBladeCell):
    """A robot that reaches the main scan's poses but stops 0.01 rad short at joint 2 afterwards."""

    def move(self, q: np.ndarray) -> RobotState:
        target = np.asarray(q, dtype=np.float64).copy()
        if len(self.targets) >= 4:
            target[1] += 0.01
        return super().move(target)


def test_check_view_readings_off_their_targets_are_refused_as_by_the_cli(
    settings: PathTransformerSettings,
    blade: Blade,
    doc: CalibrationResultDocument,
    small_run: SimulatedRun,
    clamping: np.ndarray,
) -> None:
    # The check the CLI's path --check-scan makes (services.workflows.blade.check_clampings) runs
    # on the bus as well: a scan not taken at the check views is refused, not registered.
    cell = StoppingShortCell(small_run, blade, clamping)
    scan = ScanNow(check_views_per_strip=1)
    request = PathTransformRequest(
        request_id="short", blade="nuclear-900", scan=scan, path=RASTER,
        calibration=CarriedCalibration(document=doc),
    )  # fmt: skip
    with pytest.raises(Refused, match=r"check views: q: pose 0 is 0.01 rad off check view 0 at joint 2"):
        _transformer(settings, cell).handle(request, {})
    assert cell.targets == ["blade"] * (4 + 4)  # the main scan and one view per strip were taken


def test_a_carried_scan_of_another_blade_is_refused_with_the_reason(
    settings: PathTransformerSettings,
    blade: Blade,
    doc: CalibrationResultDocument,
    small_run: SimulatedRun,
    clamping: np.ndarray,
) -> None:
    q = blade_scan_poses(small_run.nominal, blade, nominal_blade_clamping())
    scan = scan_blade(small_run.true, q, blade.mesh, clamping, np.random.default_rng(2),
                      scanner=BladeScanner(n_x=200, n_y=120))  # fmt: skip
    request = PathTransformRequest(
        request_id="wrong",
        blade="aviation-320",
        scan=CarriedScan(q=q.tolist()),
        path=RASTER,
        calibration=CarriedCalibration(document=doc),
    )
    arrays = {"points_S": scan.points_S.astype(np.float32), "pose_index": scan.pose_index}
    reply, out = _transformer(settings).handle(request, arrays)
    assert reply.state == "refused" and out == {}
    assert reply.refusal is not None and "fitness" in reply.refusal
    assert not reply.registration.accepted and reply.outputs is None


def test_unusable_requests_are_refused_with_the_reason(
    settings: PathTransformerSettings, doc: CalibrationResultDocument
) -> None:
    carried = CarriedCalibration(document=doc)
    transformer = _transformer(settings)
    cases = [
        (PathTransformRequest(request_id="a", blade="nuclear-900", calibration=ActiveCalibration()),
         "no active calibration"),
        (PathTransformRequest(request_id="b", blade="turbine-x", calibration=carried), "unknown model"),
        (PathTransformRequest(request_id="c", blade="nuclear-900", calibration=carried,
                              scan=CarriedScan(q=((0.0,) * 6,))), "'points_S' is missing"),
        (PathTransformRequest(request_id="d", blade="nuclear-900", calibration=carried), "has no scanner"),
        (PathTransformRequest(request_id="e", calibration=carried, path=CarriedPath(),
                              scan=ScanNow(poses=((0.0,) * 6,))), "'mesh_vertices' is missing"),
    ]  # fmt: skip
    for request, reason in cases:
        with pytest.raises(Refused, match=reason):
            transformer.handle(request, {})


def test_requests_that_cannot_be_served_fail_validation() -> None:
    with pytest.raises(ValidationError, match="raster path needs a named blade"):
        PathTransformRequest(request_id="r", scan=ScanNow(poses=((0.0,) * 6,)))
    with pytest.raises(ValidationError, match="not both"):
        PathTransformRequest(request_id="r", blade="nuclear-900", mesh_file="b.stl")
    with pytest.raises(ValidationError, match="schema_id"):
        PathTransformRequest.model_validate(
            {"schema_id": "grindcell.path-transform-request/1", "request_id": "r"}
        )
    for bad in ({"check_views_per_strip": 11}, {"check_views_per_strip": -1}, {"check_retract": -1.0},
                {"check_prior_sigma": 0.0}):  # fmt: skip
        scan = {"kind": "scanner", **bad}
        with pytest.raises(ValidationError, match=rf"scan\.scanner\.{next(iter(bad))}\n"):
            PathTransformRequest.model_validate({"request_id": "r", "blade": "nuclear-900", "scan": scan})
