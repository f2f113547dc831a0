"""Path-transformer handlers: plain functions from a request (and its frame arrays) to the reply.

A request is resolved into a CAD mesh, a grinding path, a calibration and a scan; then
the blade workflow (:func:`services.workflows.blade.transform_path`, the one ``grindcell register``
and ``grindcell path`` use) finds the clamping ``T_E_W`` on the calibrated cell and, unless it
refuses, turns the path into joint targets on the calibrated robot (seed eq. 1). With check
views asked for (``ScanNow.check_views_per_strip``),
the blade is scanned again next to the path once the merged scan is registered, each view refines
the clamping (``libcal.registration.register_locally``) and every waypoint is planned on the
clamping interpolated between the views of its strip. Scanning goes through a :class:`CellPort`
(the bus in the service, a fake in tests). Bad input raises :class:`~services.bus.Refused` with
the reason.
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xxhash

from libcal import CellModel, FloatArray
from libcal.blade import Blade, GrindingPath, Mesh, raster_path
from libcal.path import (
    blade_scan_poses,
    krl_program,
    nominal_blade_clamping,
    path_to_csv,
    path_to_dict,
    rapid_program,
)
from libcal.registration import (
    RegistrationModel,
    RegistrationSettings,
)
from schemas.calibration import CalibrationResultDocument
from schemas.path_transform import (
    ActiveCalibration,
    CarriedScan,
    PathOutputs,
    PathProblemSpec,
    PathTransformReply,
    PathTransformRequest,
    RasterPath,
    ScanNow,
    ScanSummary,
)
from services.bus import Refused
from services.cell.blades import named_blade
from services.cell.port import CellPort
from services.io import DocumentError, cell_from_spec, result_content_sha256
from services.io.blade_files import read_mesh, write_blade_scan
from services.path_transformer.settings import PathTransformerSettings
from services.store import CalibrationStore
from services.workflows.blade import (
    BladeScanData,
    CheckRequest,
    CheckScanner,
    StepError,
    registration_model,
    transform_path,
)

log = logging.getLogger(__name__)

#: A reply and its frame arrays.
TransformReply = tuple[PathTransformReply, dict[str, np.ndarray]]


@dataclass(frozen=True, eq=False)
class Calibration:
    """The calibrated cell that maps scans into {E}, its prior (the controller's nominal), and a label."""

    calibrated: CellModel
    nominal: CellModel
    label: str


def _array(arrays: Mapping[str, np.ndarray], name: str, why: str) -> np.ndarray:
    if name not in arrays:
        raise Refused(f"arrays: {name!r} is missing ({why}); the frame has {sorted(arrays)}")
    return arrays[name]


def blade_mesh(
    request: PathTransformRequest, arrays: Mapping[str, np.ndarray], settings: PathTransformerSettings
) -> tuple[Mesh, Blade | None]:
    """The CAD mesh in {W} (mm) to register against, and the built-in blade when one is named."""
    try:
        if request.blade is not None:
            blade = named_blade(request.blade, settings)
            return blade.mesh, blade
        if request.mesh_file is not None:
            return read_mesh(Path(request.mesh_file)), None
        why = "no blade is named, so the mesh travels in the frame"
        return Mesh(_array(arrays, "mesh_vertices", why), _array(arrays, "mesh_faces", why)), None
    except (ValueError, DocumentError) as exc:
        raise Refused(f"blade: {exc}") from None


def grinding_path(
    request: PathTransformRequest, arrays: Mapping[str, np.ndarray], blade: Blade | None
) -> GrindingPath:
    """The path in {W}: a raster over the named blade, or the waypoints carried in the frame."""
    try:
        if isinstance(request.path, RasterPath):
            assert blade is not None  # the request's validator guarantees a named blade
            p = request.path
            return raster_path(blade.spec, strips_per_side=p.strips_per_side, spacing=p.spacing, feed=p.feed)
        why = "the path is carried in the frame"
        return GrindingPath(
            _array(arrays, "path_T_W_P", why),
            _array(arrays, "path_feed", why),
            _array(arrays, "path_strip", why),
            _array(arrays, "path_side", why),
        )
    except ValueError as exc:
        raise Refused(f"path: {exc}") from None


def calibration(request: PathTransformRequest, store: CalibrationStore, bus_cell: str) -> Calibration:
    """The calibration the request asks for: the store's active one for the cell, or the one carried."""
    source = request.calibration
    doc: CalibrationResultDocument
    if isinstance(source, ActiveCalibration):
        cell = source.cell or bus_cell
        try:
            stored = store.active_calibration(cell)
        except (DocumentError, ValueError) as exc:
            raise Refused(
                f"calibration: the store's active calibration of {cell!r} is unusable: {exc}"
            ) from None
        if stored is None:
            raise Refused(
                f"calibration: cell {cell!r} has no active calibration in {store.root} "
                "(grindcell store activate), and none was carried in the request"
            )
        doc, label = stored.document, f"store:{cell}/v{stored.version} sha256:{stored.sha256[:12]}"
    else:
        doc = source.document
        label = f"inline sha256:{result_content_sha256(doc)[:12]}"
    return Calibration(cell_from_spec(doc.calibrated), cell_from_spec(doc.prior), label)


def carried_scan(scan: CarriedScan, arrays: Mapping[str, np.ndarray]) -> BladeScanData:
    """The scan carried in the frame (``points_S``, ``pose_index``) at readings ``scan.q``."""
    why = "the scan is carried in the frame"
    return BladeScanData(
        points_S=_array(arrays, "points_S", why),
        pose_index=_array(arrays, "pose_index", why),
        q=np.asarray(scan.q, dtype=np.float64),
        source="inline",
    )


def scan_poses(
    scan: ScanNow, blade: Blade | None, nominal: CellModel, T_E_W_prior: FloatArray | None
) -> FloatArray:
    """Joint targets ``(K, n)`` rad: given, or views of both sides planned on the nominal robot."""
    if scan.poses is not None:
        return np.asarray(scan.poses, dtype=np.float64)
    assert blade is not None  # the request's validator guarantees a named blade
    clamping = nominal_blade_clamping() if T_E_W_prior is None else T_E_W_prior
    try:
        return blade_scan_poses(nominal, blade, clamping, views_per_side=scan.views_per_side)
    except ValueError as exc:
        raise Refused(f"scan: {exc}") from None


def acquire(cell: CellPort, poses: FloatArray, settle_s: float) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    """Move to each pose, settle, read the robot and scan the blade.

    Returns the clouds concatenated ``(M, 3)`` float32 in {S}, the pose of each point ``(M,)`` and
    the readings ``(K, n)`` rad reported at the scans (these, not the targets, map the scan).
    """
    clouds, readings = [], []
    for target in poses:
        cell.move(target)
        time.sleep(settle_s)
        readings.append(cell.state().q)
        clouds.append(np.asarray(cell.scan(None, "blade"), dtype=np.float32))
    index = np.concatenate([np.full(len(c), k, dtype=np.int64) for k, c in enumerate(clouds)])
    return np.concatenate(clouds), index, np.asarray(readings, dtype=np.float64)


def archive_scan(
    folder: Path, points_S: np.ndarray, pose_index: np.ndarray, q: FloatArray, name: str = "scan.npz"
) -> Path:
    """Save a scan as ``folder/name`` (``points_S`` float32 mm {S}, ``pose_index``, ``q`` rad)."""
    path = folder / name
    write_blade_scan(path, points_S, pose_index, q)
    return path


def safe_name(request_id: str) -> str:
    """``request_id`` as a single path component."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", request_id)[:64] or "request"


class ModelCache:
    """Registration models by mesh content: sampling a CAD model is done once per mesh."""

    def __init__(self, spacing: float, seed: int, capacity: int = 4) -> None:
        self._spacing = spacing
        self._seed = seed
        self._capacity = capacity
        self._models: dict[str, RegistrationModel] = {}

    def get(self, mesh: Mesh) -> RegistrationModel:
        """The model of ``mesh``, sampled with ``spacing`` mm and ``default_rng(seed)``."""
        key = xxhash.xxh3_128_hexdigest(mesh.vertices.tobytes() + mesh.faces.tobytes())
        model = self._models.get(key)
        if model is None:
            model = registration_model(mesh, self._spacing, self._seed)
            if len(self._models) >= self._capacity:
                self._models.pop(next(iter(self._models)))
            self._models[key] = model
        return model


def transform(
    request: PathTransformRequest,
    model: RegistrationModel,
    path: GrindingPath,
    cal: Calibration,
    scan: BladeScanData,
    registration: RegistrationSettings,
    check_scan: CheckScanner | None = None,
) -> TransformReply:
    """Register ``scan`` on ``cal`` and, if accepted, plan ``path``: the reply and its arrays.

    :func:`services.workflows.blade.transform_path` does the work (as ``grindcell register`` and
    ``grindcell path`` do); when the request's scan asks for check views, they are planned for the
    accepted registration, taken with ``check_scan`` and registered, and the path is planned on the
    clampings they give (on the merged registration where no view was accepted).

    A refused registration is a reply with state ``refused`` and the reason, no path; so are check
    views the robot cannot take.
    """
    spec = request.scan
    check: CheckRequest | None = None
    if isinstance(spec, ScanNow) and spec.check_views_per_strip > 0:
        if check_scan is None:
            raise Refused("scan: check views need a scanner; this path transformer has none")
        check = CheckRequest(
            take=check_scan,
            per_strip=spec.check_views_per_strip,
            retract=spec.check_retract,
            prior_sigma=spec.check_prior_sigma,
        )
    log.info("registering %d points of %d views", len(scan.points_S), len(scan.q))
    try:
        outcome = transform_path(
            cal.calibrated, cal.nominal, model, path, scan,
            T_E_W_prior=None if request.T_E_W_prior is None else np.asarray(request.T_E_W_prior),
            T_T_S=None if request.T_T_S is None else np.asarray(request.T_T_S),
            settings=registration, check=check,
            header=(("calibration", cal.label), ("request", request.request_id)),
        )  # fmt: skip
    except StepError as exc:
        raise Refused(f"{exc.step}: {exc}") from None
    fig = outcome.registration
    assert fig is not None  # transform_path registers
    log.info(
        "registration %s: fitness %.3f, overlap %.3f; %s",
        "accepted" if fig.accepted else "refused", fig.fitness, fig.overlap, fig.message,
    )  # fmt: skip
    common = {
        "request_id": request.request_id,
        "calibration": cal.label,
        "scan": ScanSummary(
            source=scan.source,  # type: ignore[arg-type]
            n_poses=len(scan.q),
            n_points=len(scan.points_S),
            archive=scan.archive,
        ),
        "registration": fig,
    }
    checks = outcome.check
    if checks is not None:
        log.info(
            "check views: %d of %d accepted, shift median %s mm, max %s mm",
            checks.n_accepted, checks.n_views,
            "-" if checks.shift_median is None else f"{checks.shift_median:.4f}",
            "-" if checks.shift_max is None else f"{checks.shift_max:.4f}",
        )  # fmt: skip
        for message in checks.messages:
            log.warning("check views: %s", message)
        if checks.n_accepted == 0:
            log.warning("check views: none accepted; the path uses the merged registration")
    if outcome.refusal_kind == "check-views-unreachable":
        log.warning("check views: %s; refused", outcome.refusal)
        refusal = f"check views: {outcome.refusal} (fewer per strip or another check_retract may do)"
        return PathTransformReply(state="refused", refusal=refusal, **common), {}  # type: ignore[arg-type]
    plan = outcome.plan
    if plan is None:
        return PathTransformReply(state="refused", refusal=outcome.refusal, **common), {}  # type: ignore[arg-type]
    log.info(
        "path: branch %s, %s", plan.branch, "feasible" if plan.feasible else f"{len(plan.problems)} problems"
    )
    programs: dict[str, str] = {}
    if outcome.program_error is not None:
        log.warning("path: no robot program: %s", outcome.program_error)
    if outcome.program is not None:
        mode = "joints" if request.rapid_mode == "joints" else "robtargets"
        programs["rapid"] = rapid_program(outcome.program, module_name=request.module_name, mode=mode)
        programs["krl_src"], programs["krl_dat"] = krl_program(outcome.program, name=request.module_name[:24])
    outputs = PathOutputs(csv=path_to_csv(path, plan), json_data=path_to_dict(path, plan), **programs)
    reply = PathTransformReply(
        state="transformed",
        n_waypoints=len(path),
        branch=plan.branch,
        feasible=plan.feasible,
        problems=tuple(PathProblemSpec(index=p.index, kind=p.kind, detail=p.detail) for p in plan.problems),
        outputs=outputs,
        check_views=checks,
        **common,  # type: ignore[arg-type]
    )
    return reply, {"q": plan.q, "T_B_E": plan.T_B_E}


@dataclass
class PathTransformer:
    """Serves path-transform requests: resolves each into mesh, path, calibration and scan, then
    :func:`transform`. ``cell`` scans through the adapters; ``cell`` may be None where no request
    scans (tests with carried scans)."""

    settings: PathTransformerSettings
    store: CalibrationStore
    models: ModelCache
    cell: CellPort | None = None

    def handle(self, request: PathTransformRequest, arrays: Mapping[str, np.ndarray]) -> TransformReply:
        """The reply to ``request`` with its frame ``arrays``; :class:`Refused` for unusable input."""
        mesh, blade = blade_mesh(request, arrays, self.settings)
        path = grinding_path(request, arrays, blade)
        cal = calibration(request, self.store, self.settings.cell_id)
        log.info("request %s: %s, calibration %s", request.request_id, request.scan.kind, cal.label)
        check_scan: CheckScanner | None = None
        if isinstance(request.scan, CarriedScan):
            scan = carried_scan(request.scan, arrays)
        else:
            scan = self.scan_now(request.scan, request, blade, cal)
            check_scan = self.check_scanner(request.scan, request)
        return transform(
            request, self.models.get(mesh), path, cal, scan, self.settings.registration(), check_scan
        )

    def _folder(self, request: PathTransformRequest) -> Path:
        return self.settings.transformer_archive_dir / safe_name(request.request_id)

    def scan_now(
        self, scan: ScanNow, request: PathTransformRequest, blade: Blade | None, cal: Calibration
    ) -> BladeScanData:
        """Scan the blade through the adapters and archive the scan."""
        if self.cell is None:
            raise Refused("scan: this path transformer has no scanner; carry the scan in the request")
        prior = None if request.T_E_W_prior is None else np.asarray(request.T_E_W_prior)
        poses = scan_poses(scan, blade, cal.nominal, prior)
        log.info("scanning the blade at %d poses", len(poses))
        points, index, q = acquire(self.cell, poses, scan.settle_s)
        archive = archive_scan(self._folder(request), points, index, q)
        return BladeScanData(points, index, q, "scanner", str(archive))

    def check_scanner(self, scan: ScanNow, request: PathTransformRequest) -> CheckScanner:
        """Takes check views through the adapters (as :meth:`scan_now`), archived as ``check_scan.npz``."""
        cell = self.cell
        if cell is None:
            raise Refused("scan: this path transformer has no scanner; carry the scan in the request")

        def take(poses: FloatArray) -> BladeScanData:
            log.info("check views: %d planned, scanning", len(poses))
            points, index, q = acquire(cell, poses, scan.settle_s)
            archive = archive_scan(self._folder(request), points, index, q, "check_scan.npz")
            return BladeScanData(points, index, q, "scanner", str(archive))

        return take
