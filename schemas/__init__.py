"""Contracts of grindcell: pydantic v2 models of every file, message and REST body.

Each top-level document carries a versioned ``schema_id``; their JSON Schemas are exported to
``schemas/jsonschema/`` by ``python -m schemas.export``.
"""

from schemas.calibration import (
    CalibrationDataset,
    CalibrationResultDocument,
    FixedParameterSpec,
    Observation,
    ParameterEstimate,
    PoseResidual,
)
from schemas.cell import CellPose, CellSpec
from schemas.robot import DHRow, RobotSpec
from schemas.truth import GroundTruth, NoiseSettings

__all__ = [
    "CalibrationDataset",
    "CalibrationResultDocument",
    "CellPose",
    "CellSpec",
    "DHRow",
    "FixedParameterSpec",
    "GroundTruth",
    "NoiseSettings",
    "Observation",
    "ParameterEstimate",
    "PoseResidual",
    "RobotSpec",
]
