"""Path-transformer messages: blade registration and grinding-path transformation (seed eq. 1).

A request names four things: the blade (a built-in model by name, a mesh file on the path
transformer's side, or its mesh in the frame), the
scan (taken now through the robot and scanner adapters, or carried in the frame), the grinding
path (a raster over a named blade, or its waypoints in the frame) and the calibration (the cell's
active one from the lifecycle store, or a result document carried inline). Frame arrays:

- ``mesh_vertices`` (V, 3) <f8 mm in {W}, ``mesh_faces`` (F, 3) <i8 — when neither ``blade``
  nor ``mesh_file`` is given;
- ``points_S`` (M, 3) <f4 mm in {S}, ``pose_index`` (M,) <i8 — with a :class:`CarriedScan`;
- ``path_T_W_P`` (K, 4, 4) <f8 mm in {W}, ``path_feed`` (K,) <f8 mm/s, ``path_strip`` (K,) <i8,
  ``path_side`` (K,) <i8 — with a :class:`CarriedPath`.

Version 2 replaced version 1 (one scan at one pose, no calibration choice, no outputs), which
no service ever served. Reply version 3: a check view not accepted has a null ``shift`` (version 2
wrote 0), as ``grindcell path --json`` does; the request stays at version 2.
"""

from __future__ import annotations

from typing import Annotated, Final, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    FiniteFloat,
    JsonValue,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    model_validator,
)

from schemas.bus import BusMessage
from schemas.calibration import CalibrationResultDocument
from schemas.geometry import Transform
from schemas.jobs import DispatchToken
from schemas.store import CELL_ID_PATTERN

PATH_REQUEST_SCHEMA_ID: Final = "grindcell.path-transform-request/2"
PATH_REPLY_SCHEMA_ID: Final = "grindcell.path-transform-reply/3"

JointRows = tuple[tuple[FiniteFloat, ...], ...]

#: At most this many check views per path strip (:attr:`ScanNow.check_views_per_strip`).
MAX_CHECK_VIEWS_PER_STRIP: Final = 10


class _Part(BaseModel):
    """A frozen part of a bus message; unknown fields are ignored, as in the message."""

    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)


class ScanNow(_Part):
    """Scan the blade now: move to each pose, read the robot, ask the scanner adapter for a cloud."""

    kind: Literal["scanner"] = "scanner"
    poses: JointRows | None = Field(
        default=None,
        description="Joint targets (K, n), rad; null: views planned on the nominal robot (named blades).",
    )
    views_per_side: PositiveInt = Field(default=2, description="Planned views per blade side.")
    settle_s: NonNegativeFloat = Field(default=0.0, description="Wait after each move before scanning, s.")
    check_views_per_strip: int = Field(
        default=0,
        ge=0,
        le=MAX_CHECK_VIEWS_PER_STRIP,
        description=(
            "Check views per path strip: once the merged scan is registered, the blade is scanned "
            "again at the postures of this many waypoints of each strip, backed off the belt, each "
            "view refines the clamping and every waypoint uses the clamping interpolated between "
            "the views of its strip (libcal.registration.register_locally); 0: off."
        ),
    )
    check_retract: NonNegativeFloat = Field(
        default=50.0, description="How far a check view backs the blade off the belt along its normal, mm."
    )
    check_prior_sigma: PositiveFloat | None = Field(
        default=None,
        description=(
            "How far a check view may move the clamping from the merged registration (one sigma of "
            "the prior in translation), mm: about the calibration's error at the work; null: the "
            "merged views' spread, clipped to 0.005-0.3 mm (libcal.registration.local_prior_sigma)."
        ),
    )


class CarriedScan(_Part):
    """The scan travels in the frame (``points_S``, ``pose_index``); ``q`` are the readings per pose."""

    kind: Literal["inline"] = "inline"
    q: JointRows = Field(min_length=1, description="Joint readings (K, n) at the K poses, rad.")


class ActiveCalibration(_Part):
    """Use the cell's active calibration from the lifecycle store of the path transformer."""

    kind: Literal["active"] = "active"
    cell: str | None = Field(
        default=None, pattern=CELL_ID_PATTERN, description="Store cell id; null: the bus cell id."
    )


class CarriedCalibration(_Part):
    """Use the calibration result carried here (e.g. a calibration job's result)."""

    kind: Literal["inline"] = "inline"
    document: CalibrationResultDocument


class RasterPath(_Part):
    """Raster strips along the span over both sides of a named blade (``libcal.blade.raster_path``)."""

    kind: Literal["raster"] = "raster"
    strips_per_side: PositiveInt = 8
    spacing: PositiveFloat = Field(default=2.0, description="Waypoint spacing along a strip, mm.")
    feed: PositiveFloat = Field(default=20.0, description="Contact feed speed, mm/s.")


class CarriedPath(_Part):
    """The waypoints travel in the frame (``path_T_W_P``, ``path_feed``, ``path_strip``, ``path_side``)."""

    kind: Literal["inline"] = "inline"


class PathTransformRequest(BusMessage):
    """Register a blade scan to its CAD model and turn a grinding path into robot targets."""

    schema_id: Literal["grindcell.path-transform-request/2"] = PATH_REQUEST_SCHEMA_ID
    request_id: str = Field(min_length=1)
    blade: str | None = Field(default=None, description="A built-in blade model, e.g. 'nuclear-900'.")
    mesh_file: str | None = Field(
        default=None,
        description="A CAD mesh (STL/PLY/OBJ, mm, {W}) on the path transformer's file system.",
    )
    scan: Annotated[ScanNow | CarriedScan, Field(discriminator="kind")] = Field(default_factory=ScanNow)
    path: Annotated[RasterPath | CarriedPath, Field(discriminator="kind")] = Field(default_factory=RasterPath)
    calibration: Annotated[ActiveCalibration | CarriedCalibration, Field(discriminator="kind")] = Field(
        default_factory=ActiveCalibration
    )
    T_T_S: Transform | None = Field(
        default=None,
        description=(
            "The world (scanner) frame {S} in the belt contact frame {T}, mm (the belt is cell "
            "configuration in {S}; eq. (1)'s T_T_B is T_T_S · the calibrated T_S_B); null: the "
            "simulated cell's belt."
        ),
    )
    T_E_W_prior: Transform | None = Field(
        default=None, description="A starting clamping of {W} in {E}, mm; null: search without one."
    )
    rapid_mode: Literal["joints", "robtargets"] = Field(
        default="joints",
        description=(
            "RAPID output: calibrated joint targets (MoveAbsJ), or nominal-model robtargets of the "
            "belt tool in the blade work object (MoveL)."
        ),
    )
    module_name: str = Field(default="GrindPath", pattern=r"^[A-Za-z][A-Za-z0-9_]{0,31}$")
    token: DispatchToken | None = Field(
        default=None,
        description=(
            "Per-request secret of the caller: the path transformer signs its reply with it "
            "(HMAC-SHA256 of the reply frame, in the reply's attachment) and the caller takes only a "
            "reply that verifies and names this request_id."
        ),
    )

    @model_validator(mode="after")
    def _named_blade_where_needed(self) -> PathTransformRequest:
        if self.blade is not None and self.mesh_file is not None:
            raise ValueError("blade, mesh_file: name a built-in blade or a mesh file, not both")
        if self.blade is None and isinstance(self.path, RasterPath):
            raise ValueError("path: a raster path needs a named blade; carry the waypoints for a mesh")
        if self.blade is None and isinstance(self.scan, ScanNow) and self.scan.poses is None:
            raise ValueError("scan.poses: planned views need a named blade; give the joint targets")
        return self


class RegistrationFigures(_Part):
    """What ``libcal.registration`` found, with the figures that say how far to trust it."""

    T_E_W: Transform = Field(description="CAD frame {W} in the flange frame {E}, mm.")
    accepted: bool
    message: str
    fitness: NonNegativeFloat = Field(
        description="Fraction of the scan within the inlier distance of the CAD."
    )
    inlier_rmse: NonNegativeFloat | None = Field(
        description="RMS of the inliers' distances, mm; null: no inliers."
    )
    overlap: NonNegativeFloat = Field(description="Fraction of the model's surface the scan covers.")
    condition_number: NonNegativeFloat | None = Field(
        description="Of the fine normal matrix; null: infinite."
    )
    covariance: JointRows | None = Field(
        description="(6, 6) of the twist (mm, rad) in {W}; null where not finite."
    )
    candidate_scores: tuple[FiniteFloat, ...] = Field(description="Coarse inlier fractions, best first.")
    n_points: NonNegativeInt
    iterations: NonNegativeInt
    timings: dict[str, NonNegativeFloat] = Field(description="Seconds per stage.")
    view_offsets: tuple[FiniteFloat | None, ...] = Field(
        default=(),
        description=(
            "Per scan view (robot pose): median signed distance of its points to the registered CAD "
            "along the normal, mm; null: no points near the model. Views microns apart agree; one "
            "tenths of a millimetre off the others says the calibration is off at that pose."
        ),
    )

    @property
    def view_spread(self) -> float:
        """Largest minus smallest known :attr:`view_offsets`, mm (0 for fewer than two)."""
        known = [v for v in self.view_offsets if v is not None]
        return max(known) - min(known) if len(known) > 1 else 0.0


class PathProblemSpec(_Part):
    """One waypoint the robot cannot execute as planned (``libcal.path.PathProblem``)."""

    index: NonNegativeInt
    kind: str
    detail: str


class ScanSummary(_Part):
    """Which scan was registered."""

    source: Literal["scanner", "inline"]
    n_poses: PositiveInt
    n_points: NonNegativeInt
    archive: str | None = Field(default=None, description="Where the scan was archived (scanner scans).")


class CheckViewFigures(_Part):
    """The check views taken next to the path and how far each moved the clamping."""

    n_views: NonNegativeInt = Field(description="Check views taken (per strip × strips, fewer where shared).")
    n_accepted: NonNegativeInt = Field(description="Views whose refined clamping is used.")
    per_strip: PositiveInt = Field(description="Check views asked for per strip.")
    retract: NonNegativeFloat = Field(description="How far the blade was backed off the belt, mm.")
    prior_sigma: PositiveFloat = Field(description="The prior's sigma in translation, mm.")
    waypoints: tuple[NonNegativeInt, ...] = Field(description="The waypoint whose posture each view took.")
    accepted: tuple[bool, ...] = Field(description="Per view: its refined clamping is used.")
    shift: tuple[NonNegativeFloat | None, ...] = Field(
        description=(
            "Per view: RMS distance over the model's surface between its clamping and the merged "
            "registration's, mm; null where not accepted."
        )
    )
    shift_median: NonNegativeFloat | None = Field(
        description="Median shift of the accepted views, mm; null: none accepted."
    )
    shift_max: NonNegativeFloat | None = Field(
        description="Largest shift of the accepted views, mm; null: none accepted."
    )
    n_points: NonNegativeInt = Field(description="Points of all check views.")
    archive: str | None = Field(default=None, description="Where the check views' scan was archived.")
    messages: tuple[str, ...] = Field(
        default=(), description="Why each view not accepted kept the merged clamping."
    )


class PathOutputs(_Part):
    """The path as the controller and the MES take it."""

    rapid: str | None = Field(
        default=None,
        description=(
            "ABB RAPID module: the belt as the stationary tool, the blade as the robot-held work "
            "object, approach and retract off the belt; null: the path is not feasible."
        ),
    )
    krl_src: str | None = Field(default=None, description="KUKA KRL .src (external TCP); null: not feasible.")
    krl_dat: str | None = Field(default=None, description="KUKA KRL .dat of krl_src; null: not feasible.")
    csv: str = Field(description="One row per waypoint.")
    json_data: dict[str, JsonValue] = Field(description="Waypoints, joint targets and problems as data.")


class PathTransformReply(BusMessage):
    """The registration and, unless it was refused, the joint path; arrays ``q`` (N, n) <f8 rad and
    ``T_B_E`` (N, 4, 4) <f8 mm (the flange targets) travel in the frame."""

    schema_id: Literal["grindcell.path-transform-reply/3"] = PATH_REPLY_SCHEMA_ID
    request_id: str
    state: Literal["transformed", "refused"]
    refusal: str | None = Field(
        default=None,
        description="Why it was refused: the registration, or check views the robot cannot take.",
    )
    calibration: str = Field(description="Which calibration mapped the scan into {E}.")
    scan: ScanSummary
    registration: RegistrationFigures
    n_waypoints: NonNegativeInt = 0
    branch: int | None = Field(default=None, description="Arm configuration kept along the path.")
    feasible: bool | None = None
    problems: tuple[PathProblemSpec, ...] = ()
    outputs: PathOutputs | None = None
    check_views: CheckViewFigures | None = Field(
        default=None, description="The check views, when the request asked for them and they were taken."
    )
