"""A cell model contract: robot DH table, scanner pose ``T_S_B`` and sphere centre ``c_E``."""

from __future__ import annotations

from pydantic import Field

from schemas._base import StrictModel
from schemas.geometry import Transform, Vector3
from schemas.robot import RobotSpec


class CellPose(StrictModel):
    """Where the scanner and the sphere are: ``T_S_B`` and ``c_E`` (a guess, or estimated)."""

    T_S_B: Transform = Field(description="Robot base {B} into scanner {S}, mm.")
    c_E: Vector3 = Field(description="Criterion-sphere centre in the flange frame {E}, mm.")


class CellSpec(CellPose):
    """What the scanner sees: ``c_S = T_S_B · T_B_E(q; robot) · c_E``."""

    robot: RobotSpec
