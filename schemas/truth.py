"""The ground truth of a simulation, kept apart from the files it generated: of a calibration run
(beside its dataset), and of a simulated blade scan's clamping (beside the scan)."""

from __future__ import annotations

from typing import Final, Literal

from pydantic import Field, NonNegativeFloat, NonNegativeInt

from schemas._base import Document, StrictModel
from schemas.cell import CellSpec
from schemas.geometry import Transform

TRUTH_SCHEMA_ID: Final = "grindcell.ground-truth/1"
BLADE_CLAMPING_TRUTH_SCHEMA_ID: Final = "grindcell.blade-clamping-truth/1"

PoseSet = Literal["physical", "uniform", "paper-pairs", "planned"]


class NoiseSettings(StrictModel):
    """The measurement noise the simulation added."""

    centre_sigma: NonNegativeFloat = Field(description="Scanner noise per axis of the centre, mm.")
    repeatability: NonNegativeFloat = Field(
        description="Robot repeatability, ISO 9283 RP, mm (isotropic flange scatter in {B})."
    )


class GroundTruth(Document):
    """The true cell behind a simulated dataset (and its held-out set), and how it was drawn."""

    schema_id: Literal["grindcell.ground-truth/1"] = TRUTH_SCHEMA_ID
    cell: CellSpec = Field(description="True robot (nominal + DH errors), true T_S_B and c_E.")
    robot_name: str = Field(
        description="Name of the nominal robot the truth was derived from (built-in or a robot file's)."
    )
    pose_set: PoseSet = Field(description="How the poses were generated.")
    noise: NoiseSettings
    seed: NonNegativeInt = Field(description="Seed of the numpy Generator that drew everything.")


class BladeClampingTruth(Document):
    """The true clamping behind a simulated blade scan (``<stem>.clamping.json``), for checks only.

    Both transforms are {W} (the blade's CAD frame) in the *true* cell's flange frame {E}, mm: a
    calibration from sphere centres fixes {E} only up to its gauge, so compare with a registration
    made on that true cell.
    """

    schema_id: Literal["grindcell.blade-clamping-truth/1"] = BLADE_CLAMPING_TRUTH_SCHEMA_ID
    blade: str = Field(description="Name of the blade scanned (its spec's name).")
    seed: NonNegativeInt = Field(description="Seed of the clamping error and the scanner noise.")
    T_E_W_true: Transform = Field(description="The clamping scanned: {W} in the true {E}, mm.")
    T_E_W_nominal: Transform = Field(description="The nominal clamping it is off from, mm.")
    check_views: str | None = Field(
        default=None,
        description="The check-views file whose joint targets were scanned, as given; null: the main views.",
    )
    note: str = Field(
        default="simulation truth in the true cell's {E}; compare with a registration on that cell",
        description="For a reader of the file: what the truth is relative to.",
    )
