"""REST bodies of the gateway (pydantic v2): request bodies forbid unknown fields."""

from __future__ import annotations

import math
from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, field_validator, model_validator

from libcal.blade import MAX_RASTER_WAYPOINTS, raster_waypoint_count
from libcal.planning import MIN_POSES_6R
from schemas.path_transform import MAX_CHECK_VIEWS_PER_STRIP
from services.cell.blades import BLADE_SPECS
from services.gateway.db.models import JobStatus

#: The largest joint target a request may name, rad: a full turn each way holds the joint range of
#: every built-in robot (a test checks), and the robot adapter refuses what its robot cannot reach.
MAX_JOINT_TARGET_RAD = 2 * math.pi
#: A joint target (rad): finite and within ±:data:`MAX_JOINT_TARGET_RAD`.
JointTarget = Annotated[FiniteFloat, Field(ge=-MAX_JOINT_TARGET_RAD, le=MAX_JOINT_TARGET_RAD)]
#: One pose's joint targets (6 joints), rad.
JointTargets = Annotated[list[JointTarget], Field(min_length=6, max_length=6)]

MesId = Annotated[
    str, Field(min_length=1, max_length=128, pattern=r"^[\x21-\x7e]([\x20-\x7e]*[\x21-\x7e])?$")
]

_JOB_EXAMPLE: dict[str, Any] = {
    "job_order": "WO-2026-00417",
    "equipment": "GRIND-CELL-03",
    "blade_serial": "BLD-88231-A",
    "plan": 20,
    "seed": 7,
}


#: The configuration of every REST request body: unknown fields refused, and strict types — a
#: JSON number for a number (``"12"`` is refused) and ``true``/``false`` for a flag (``"yes"`` is
#: refused); a JSON integer still reads as a float.
REQUEST_CONFIG = ConfigDict(extra="forbid", frozen=True, strict=True)


class RequestBody(BaseModel):
    """A REST request body: unknown fields are refused, types are strict (:data:`REQUEST_CONFIG`)."""

    model_config = REQUEST_CONFIG


class MesIdentifiers(RequestBody):
    """The MES's own identifiers, stored and echoed."""

    job_order: MesId = Field(description="The MES job order.")
    equipment: MesId = Field(description="The MES equipment (cell) identifier.")
    blade_serial: MesId | None = Field(default=None, description="Blade serial number, if any.")


class CalibrationJobCreate(MesIdentifiers):
    """Start a calibration of the cell: at given joint targets, or at ``plan`` planned poses."""

    model_config = ConfigDict(**REQUEST_CONFIG, json_schema_extra={"examples": [_JOB_EXAMPLE]})

    poses: list[JointTargets] | None = Field(
        default=None,
        min_length=10,
        max_length=500,
        description=f"Joint targets (N, 6), rad, each within ±{MAX_JOINT_TARGET_RAD:.4f}.",
    )
    plan: int | None = Field(
        default=None,
        ge=MIN_POSES_6R,
        le=500,
        description=f"Plan this many poses instead (at least {MIN_POSES_6R}: what the planner needs).",
    )
    seed: int = Field(default=0, ge=0, le=2**31 - 1, description="Seeds the planner and the sphere fits.")
    settle_s: float = Field(default=0.0, ge=0.0, le=10.0, description="Wait after each move, s.")

    @model_validator(mode="after")
    def _one_source(self) -> CalibrationJobCreate:
        if (self.poses is None) == (self.plan is None):
            raise ValueError("give either poses (joint targets) or plan (a pose count), not both or neither")
        return self


class JobProgress(BaseModel):
    """How far a job got."""

    phase: str | None = Field(description="The solver's last state: planning, measuring, solving, …")
    poses_done: int = Field(description="Poses measured so far.")
    poses_total: int | None = Field(description="Poses of the job, once known.")
    fraction: float = Field(ge=0.0, le=1.0, description="poses_done / poses_total (1 when finished).")
    message: str


class CalibrationRefOut(BaseModel):
    """A stored calibration."""

    id: str = Field(examples=["cell1:v3"])
    cell_id: str
    version: int
    href: str = Field(examples=["/v1/calibrations/cell1:v3"])


class CalibrationJob(BaseModel):
    """A calibration job resource."""

    id: str = Field(examples=["cj-5f0c2b1e9a7d4c3b8e21"])
    href: str
    cell_id: str
    status: JobStatus
    job_order: str
    equipment: str
    blade_serial: str | None
    progress: JobProgress
    attempts: int = Field(description="Times the job was handed to the solver (> 1 after a resume).")
    error: dict[str, Any] | None = Field(description="RFC 9457 problem of a failed or cancelled job.")
    result: CalibrationRefOut | None = Field(description="The calibration the job produced.")
    report: str | None = Field(description="Link to the calibration's HTML report.")
    idempotency_key: str | None
    correlation_id: str | None = Field(
        description="X-Correlation-ID of the request that created it; the cell's logs of its work carry it."
    )
    created_at: datetime
    started_at: datetime | None
    updated_at: datetime
    finished_at: datetime | None


class CalibrationJobPage(BaseModel):
    """One page of jobs, newest first; ``next_cursor`` fetches the next."""

    items: list[CalibrationJob]
    next_cursor: str | None


class ObservationOut(BaseModel):
    """One measured pose."""

    attempt: int
    pose_index: int
    centre_S: tuple[float, float, float] | None = Field(description="Fitted sphere centre in {S}, mm.")
    n_points: int | None
    message: str
    stamp: datetime


class ObservationList(BaseModel):
    """The poses of a job's latest attempt."""

    items: list[ObservationOut]


class Verdict(BaseModel):
    """The go/no-go verdict recorded with a calibration."""

    accepted: bool
    failed: list[str]


class FitVerdict(BaseModel):
    """The fit's own go/no-go, made when it was computed (convergence, χ² against the noise)."""

    verdict: Literal["go", "no-go"]
    reasons: list[str] = Field(description="'<name>: <reason>' per reason; empty for go.")


class Calibration(BaseModel):
    """A stored calibration: summary figures and links."""

    id: str
    cell_id: str
    version: int
    sha256: str
    method: str
    created: datetime
    residual_rms_mm: float
    rank: int
    condition_number: float
    identified: list[str]
    fixed: list[str]
    verdict: Verdict | None
    fit_check: FitVerdict | None = Field(default=None, description="Null: computed before fits were checked.")
    active: bool
    links: dict[str, str]


class CalibrationList(BaseModel):
    """A cell's calibrations by version, and problems with unreadable files."""

    items: list[Calibration]
    problems: list[str]


class ActivateRequest(RequestBody):
    """Make a calibration the active one of its cell."""

    force: bool = Field(default=False, description="Activate without a GO verdict (needs the admin scope).")


class Activation(BaseModel):
    """The cell's activation after the request."""

    cell_id: str
    version: int
    sequence: int
    accepted: bool | None
    forced: bool
    previous_version: int | None
    changed: bool
    activated: datetime


class Comparison(BaseModel):
    """Predicted flange-position differences of two calibrations over the workspace, mm."""

    a: str
    b: str
    workspace: str
    n: int
    mean_mm: float
    rms_mm: float
    p95_mm: float
    max_mm: float


class CellServices(BaseModel):
    """The cell's services on the bus, from their liveliness tokens."""

    cell_id: str
    present: list[str]
    missing: list[str]


class RobotStateOut(BaseModel):
    """The robot's readings now."""

    q: list[float] = Field(description="Joint readings, rad.")
    T_B_E: list[list[float]] = Field(description="Nominal flange pose in {B}, mm.")
    moving: bool
    stamp: datetime


class Artifact(BaseModel):
    """An uploaded blade model, grinding path, blade scan or calibration dataset."""

    id: str
    kind: Literal["blade-model", "path", "blade-scan", "dataset"]
    name: str
    sha256: str
    size_bytes: int
    media_type: str
    summary: dict[str, Any]
    created_at: datetime
    href: str


class ArtifactList(BaseModel):
    """Uploads of one kind, newest first."""

    items: list[Artifact]


class RasterSpec(RequestBody):
    """A raster path over a built-in blade (``libcal.blade.raster_path``)."""

    strips_per_side: int = Field(default=8, ge=1, le=100)
    spacing: float = Field(default=2.0, gt=0.0, le=200.0, description="Waypoint spacing, mm.")
    feed: float = Field(default=20.0, gt=0.0, le=1000.0, description="Contact feed, mm/s.")


class BladeRegistrationCreate(MesIdentifiers):
    """Register the clamped blade to its model on a calibration, and plan the path.

    The model is a built-in blade (``blade``) or an uploaded mesh (``blade_model_id``); the scan
    is taken now (``scan_source: scan``, at ``scan_poses`` or at views planned for a built-in
    blade) or an uploaded one (``scan_source: upload`` with ``scan_id``); the path a raster over a
    built-in blade (``raster``) or an uploaded path (``path_id``). An uploaded mesh needs an
    uploaded path, and the scan poses unless the scan is uploaded. A scan taken now can be
    followed by check views next to the path (``check_views_per_strip``), which refine the
    clamping where the blade is ground.
    """

    model_config = ConfigDict(
        **REQUEST_CONFIG,
        json_schema_extra={
            "examples": [
                {
                    "job_order": "WO-2026-00417",
                    "equipment": "GRIND-CELL-03",
                    "blade_serial": "BLD-88231-A",
                    "blade": "nuclear-900",
                    "raster": {"strips_per_side": 4, "spacing": 20.0},
                }
            ]
        },
    )

    blade: str | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        description=f"A built-in blade: {', '.join(sorted(BLADE_SPECS))}.",
    )
    blade_model_id: str | None = Field(default=None, max_length=64, description="An uploaded blade model.")
    path_id: str | None = Field(default=None, max_length=64, description="An uploaded path.")
    raster: RasterSpec | None = Field(default=None, description="Raster over the built-in blade.")
    calibration: str | None = Field(
        default=None, max_length=100, description="A calibration id (e.g. cell1:v3); default the active one."
    )
    scan_poses: list[JointTargets] | None = Field(
        default=None, min_length=1, max_length=50, description="Joint targets of the scan views, rad."
    )
    views_per_side: int = Field(default=2, ge=1, le=10, description="Planned views per side (built-in).")
    scan_source: Literal["scan", "upload"] = Field(
        default="scan", description="scan: scan the blade now; upload: register the uploaded scan_id."
    )
    scan_id: str | None = Field(
        default=None, max_length=64, description="An uploaded blade scan (with scan_source upload)."
    )
    rapid_mode: Literal["joints", "robtargets"] = "joints"
    check_views_per_strip: int = Field(
        default=0,
        ge=0,
        le=MAX_CHECK_VIEWS_PER_STRIP,
        description=(
            "With scan_source scan: after the registration, scan the blade again at the postures "
            "of this many waypoints per path strip, backed off the belt; each view refines the "
            "clamping and every waypoint uses the clamping interpolated between the views of its "
            "strip. 0: off."
        ),
    )
    check_retract: float = Field(
        default=50.0,
        ge=0.0,
        le=500.0,
        description="With check views: how far they back the blade off the belt along its normal, mm.",
    )
    check_prior_sigma: float | None = Field(
        default=None,
        gt=0.0,
        le=10.0,
        description=(
            "With check views: how far a view may move the clamping from the registration (one "
            "sigma in translation), mm — about the calibration's error at the work; null: the "
            "merged scan views' spread, clipped to 0.005-0.3 mm."
        ),
    )
    prior_standoff: float | None = Field(
        default=None,
        gt=0.0,
        le=2000.0,
        description=(
            "A nominal starting clamping for the registration (and the planned scan views), as "
            "grindcell register --prior nominal: the root's bottom face this far out along z_E, mm; "
            "null: searched without one (the views planned at the nominal 60 mm)."
        ),
    )
    prior_rotvec_deg: list[FiniteFloat] | None = Field(
        default=None,
        min_length=3,
        max_length=3,
        description="With prior_standoff: {W} turned in {E} by this rotation vector [rx, ry, rz], degrees.",
    )

    @field_validator("blade")
    @classmethod
    def _builtin(cls, blade: str | None) -> str | None:
        if blade is not None and blade not in BLADE_SPECS:
            raise ValueError(f"not a built-in blade; built-in blades are {', '.join(sorted(BLADE_SPECS))}")
        return blade

    @model_validator(mode="after")
    def _sources(self) -> BladeRegistrationCreate:
        if self.blade is not None and self.raster is not None:
            r = self.raster
            n = raster_waypoint_count(
                BLADE_SPECS[self.blade], strips_per_side=r.strips_per_side, spacing=r.spacing
            )
            if n > MAX_RASTER_WAYPOINTS:
                raise ValueError(
                    f"raster: spacing {r.spacing} mm over {2 * r.strips_per_side} strips of {self.blade} "
                    f"makes {n} waypoints; at most {MAX_RASTER_WAYPOINTS}"
                )
        if (self.blade is None) == (self.blade_model_id is None):
            raise ValueError("give either blade (built-in) or blade_model_id (uploaded), not both or neither")
        if self.path_id is not None and self.raster is not None:
            raise ValueError("give either path_id or raster, not both")
        if self.prior_rotvec_deg is not None and self.prior_standoff is None:
            raise ValueError("prior_rotvec_deg turns the nominal prior; give prior_standoff too")
        uploaded_scan = self.scan_source == "upload"
        if uploaded_scan != (self.scan_id is not None):
            raise ValueError("scan_id names the uploaded scan of scan_source upload, and only then")
        if uploaded_scan and self.scan_poses is not None:
            raise ValueError("scan_poses are for scanning now; an uploaded scan has its own readings")
        if uploaded_scan:
            given: list[str] = [
                f for f in ("check_retract", "check_prior_sigma") if f in self.model_fields_set
            ]
            if self.check_views_per_strip:
                given.insert(0, "check_views_per_strip")
            if given:
                raise ValueError(
                    f"{', '.join(given)}: check views are scanned now, after the registration; "
                    "they need scan_source scan, not upload"
                )
        if self.blade_model_id is not None and (
            self.path_id is None or (self.scan_poses is None and not uploaded_scan)
        ):
            raise ValueError("an uploaded blade model needs path_id, and scan_poses or an uploaded scan")
        return self


RegistrationStatus = Literal["queued", "running", "succeeded", "refused", "failed"]


class BladeRegistration(BaseModel):
    """A blade registration resource."""

    id: str
    href: str
    cell_id: str
    status: RegistrationStatus
    job_order: str
    equipment: str
    blade_serial: str | None
    request: dict[str, Any]
    calibration: CalibrationRefOut
    attempts: int
    message: str
    outcome: dict[str, Any] | None = Field(
        description=(
            "Registration figures (T_E_W, fitness, inlier RMSE, overlap, …), scan, path feasibility, "
            "and check_views (views taken and accepted, their shifts in mm, messages) when asked for."
        )
    )
    targets: dict[str, str] | None = Field(
        description="Download links of the robot targets: rapid, krl-src, krl-dat, csv, json."
    )
    error: dict[str, Any] | None
    idempotency_key: str | None
    correlation_id: str | None = Field(
        description="X-Correlation-ID of the request that created it; the cell's logs of its work carry it."
    )
    created_at: datetime
    started_at: datetime | None
    updated_at: datetime
    finished_at: datetime | None


class BladeRegistrationPage(BaseModel):
    """One page of registrations, newest first."""

    items: list[BladeRegistration]
    next_cursor: str | None


class ApiKeyCreate(RequestBody):
    """A new API key."""

    name: str = Field(min_length=1, max_length=128, examples=["mes-line-3"])
    scopes: list[Literal["read", "operate", "admin"]] = Field(min_length=1, examples=[["read", "operate"]])


class ApiKeyOut(BaseModel):
    """An API key (its secret is only in the ``X-Api-Key-Secret`` header of the answer that made it)."""

    id: str
    name: str
    scopes: list[str]
    revoked: bool
    created_at: datetime


class ApiKeyList(BaseModel):
    """Every API key."""

    items: list[ApiKeyOut]
