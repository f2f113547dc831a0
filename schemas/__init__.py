"""Contracts of grindcell: pydantic v2 models of every file, message and REST body.

Each top-level document carries a versioned ``schema_id``; their JSON Schemas are exported to
``schemas/jsonschema/`` by ``python -m schemas.export``.
"""

from typing import TYPE_CHECKING

from schemas._lazy import lazy_exports

if TYPE_CHECKING:
    from schemas.blade import BladeRegistrationDocument, CheckViewRow, CheckViewsDocument
    from schemas.calibration import (
        CalibrationDataset,
        CalibrationResultDocument,
        FixedParameterSpec,
        Observation,
        OutlierPose,
        ParameterEstimate,
        PoseResidual,
    )
    from schemas.cell import CellPose, CellSpec
    from schemas.planning import BoxSpec, PlannedPose, PosePlan, VolumeSpec
    from schemas.robot import DHRow, RobotSpec
    from schemas.setup import CellSetupDocument
    from schemas.store import Activation
    from schemas.truth import BladeClampingTruth, GroundTruth, NoiseSettings
    from schemas.verification import (
        AcceptanceCheck,
        AcceptanceRecord,
        AcceptanceThresholds,
        AcceptanceThresholdsFile,
        CalibrationRef,
        ComparisonReport,
        Figures,
        HoldoutRecord,
        ParameterChange,
        RecheckReport,
    )
else:
    lazy_exports(__name__, __file__)

__all__ = [
    "AcceptanceCheck",
    "AcceptanceRecord",
    "AcceptanceThresholds",
    "AcceptanceThresholdsFile",
    "Activation",
    "BladeClampingTruth",
    "BladeRegistrationDocument",
    "BoxSpec",
    "CalibrationDataset",
    "CalibrationRef",
    "CalibrationResultDocument",
    "CellPose",
    "CellSetupDocument",
    "CellSpec",
    "CheckViewRow",
    "CheckViewsDocument",
    "ComparisonReport",
    "DHRow",
    "Figures",
    "FixedParameterSpec",
    "GroundTruth",
    "HoldoutRecord",
    "NoiseSettings",
    "Observation",
    "OutlierPose",
    "ParameterChange",
    "ParameterEstimate",
    "PlannedPose",
    "PosePlan",
    "PoseResidual",
    "RecheckReport",
    "RobotSpec",
    "VolumeSpec",
]
