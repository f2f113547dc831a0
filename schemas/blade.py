"""Blade files: the registration ``grindcell register`` writes and the check views ``grindcell
check-views`` writes (the path command reads both).

Lengths mm, angles rad. A registration's ``T_E_W`` is {W} in the calibrated flange frame {E}, or,
for a fixture-mounted part (``frame: "scanner"``), {W} in the scanner frame {S}.
"""

from __future__ import annotations

from typing import Final, Literal

from pydantic import Field, FiniteFloat, NonNegativeFloat, NonNegativeInt, PositiveInt, model_validator

from schemas._base import Document, StrictModel
from schemas.geometry import Transform
from schemas.path_transform import RegistrationFigures

BLADE_REGISTRATION_SCHEMA_ID: Final = "grindcell.blade-registration/1"
CHECK_VIEWS_SCHEMA_ID: Final = "grindcell.check-views/1"

#: Where a registered scan's points were: mapped {S} → {E} with a calibration at the robot's
#: readings, given in {E} already, or in {S} for a part on a fixture (no robot).
ScanFrame = Literal["scanner-robot", "flange", "fixture"]


class BladeRegistrationDocument(Document):
    """What a blade registration found, and from what."""

    schema_id: Literal["grindcell.blade-registration/1"] = BLADE_REGISTRATION_SCHEMA_ID
    scan: str = Field(description="The scan file(s), as given.")
    model: str = Field(description="The CAD mesh file, as given.")
    scan_frame: ScanFrame = Field(
        default="scanner-robot",
        description=(
            "scanner-robot: clouds in {S} at joint readings, mapped into {E} with the calibration; "
            "flange: clouds given in {E}; fixture: clouds in {S} of a part on a fixture, T_E_W is "
            "then {W} in {S}."
        ),
    )
    calibration: str | None = Field(
        description="The calibration file that mapped the scan into {E}; null: none was used."
    )
    calibration_sha256: str | None = Field(
        description="Content digest of that calibration; T_E_W holds on it only. Null: none."
    )
    T_E_W_prior: Transform | None = Field(
        default=None, description="The starting clamping given, mm; null: searched without one."
    )
    registration: RegistrationFigures

    @model_validator(mode="after")
    def _calibration_where_mapped(self) -> BladeRegistrationDocument:
        if self.scan_frame == "scanner-robot" and (
            self.calibration is None or self.calibration_sha256 is None
        ):
            raise ValueError("calibration, calibration_sha256: a scan mapped from {S} names its calibration")
        return self


class CheckViewRow(StrictModel):
    """One check view: the waypoint whose posture it takes, its strip, its joint targets (rad)."""

    waypoint: NonNegativeInt
    strip: int
    q_rad: list[FiniteFloat] = Field(min_length=1)


class CheckViewsDocument(Document):
    """Check views of a grinding path and what they were planned for."""

    schema_id: Literal["grindcell.check-views/1"] = CHECK_VIEWS_SCHEMA_ID
    units: dict[str, str] = Field(default_factory=lambda: {"length": "mm", "angle": "rad"})
    path: str = Field(description="The path file, as given.")
    waypoints: PositiveInt = Field(description="Waypoints of that path.")
    registration: str = Field(description="The registration file of the clamping, as given.")
    calibration: str = Field(description="The calibration file the targets were solved on, as given.")
    calibration_sha256: str = Field(description="Content digest of that calibration.")
    T_E_W: Transform = Field(description="The registered clamping the views were planned for, mm.")
    T_T_S: Transform = Field(description="The belt frame the views are backed off from, mm.")
    per_strip: PositiveInt = Field(description="Views asked for per strip (a strip may have fewer).")
    retract_mm: NonNegativeFloat = Field(description="How far the blade is backed off the belt, mm.")
    views: list[CheckViewRow] = Field(min_length=1)

    @model_validator(mode="after")
    def _views_in_path_order(self) -> CheckViewsDocument:
        n = len(self.views[0].q_rad)
        for k, row in enumerate(self.views):
            if len(row.q_rad) != n:
                raise ValueError(f"views[{k}].q_rad: {len(row.q_rad)} joints, views[0] has {n}")
            if row.waypoint >= self.waypoints:
                raise ValueError(
                    f"views[{k}].waypoint: {row.waypoint}, beyond the path's {self.waypoints} waypoints"
                )
            if k and row.waypoint <= self.views[k - 1].waypoint:
                raise ValueError(f"views[{k}].waypoint: {row.waypoint}, not after views[{k - 1}]'s")
        return self
