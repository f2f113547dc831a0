"""Export the JSON Schema of every document to ``schemas/jsonschema/<name>.json``.

Run ``python -m schemas.export`` after changing a model; a test fails while the committed files
differ from what the models produce.
"""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import BaseModel

from schemas.blade import BladeRegistrationDocument, CheckViewsDocument
from schemas.bus import ErrorReply
from schemas.calibration import CalibrationDataset, CalibrationResultDocument
from schemas.jobs import (
    CancelCalibration,
    JobAck,
    JobStatus,
    ProgressEvent,
    QueryCalibration,
    ResultEvent,
    StartCalibration,
)
from schemas.motion import MoveReply, MoveRequest, RobotState, StateRequest, SweepReply, SweepRequest
from schemas.path_transform import PathTransformReply, PathTransformRequest
from schemas.planning import PosePlan
from schemas.robot import RobotSpec
from schemas.scan import ScanReply, ScanRequest
from schemas.setup import CellSetupDocument
from schemas.store import Activation
from schemas.truth import BladeClampingTruth, GroundTruth
from schemas.verification import AcceptanceThresholdsFile, ComparisonReport, RecheckReport

#: File stem → model, for every document with a committed JSON Schema.
DOCUMENTS: dict[str, type[BaseModel]] = {
    "acceptance-thresholds": AcceptanceThresholdsFile,
    "activation": Activation,
    "blade-clamping-truth": BladeClampingTruth,
    "blade-registration": BladeRegistrationDocument,
    "calibration-comparison": ComparisonReport,
    "calibration-dataset": CalibrationDataset,
    "calibration-result": CalibrationResultDocument,
    "cell-setup": CellSetupDocument,
    "check-views": CheckViewsDocument,
    "ground-truth": GroundTruth,
    "pose-plan": PosePlan,
    "recheck-report": RecheckReport,
    "robot": RobotSpec,
}

#: File stem → model, for every bus message (readers ignore unknown fields, so no
#: ``additionalProperties: false`` here).
MESSAGES: dict[str, type[BaseModel]] = {
    "bus-error": ErrorReply,
    "bus-calibration-cancel": CancelCalibration,
    "bus-calibration-query": QueryCalibration,
    "bus-calibration-start": StartCalibration,
    "bus-job-ack": JobAck,
    "bus-job-progress": ProgressEvent,
    "bus-job-status": JobStatus,
    "bus-job-result": ResultEvent,
    "bus-move-reply": MoveReply,
    "bus-move-request": MoveRequest,
    "bus-sweep-reply": SweepReply,
    "bus-sweep-request": SweepRequest,
    "bus-path-transform-reply": PathTransformReply,
    "bus-path-transform-request": PathTransformRequest,
    "bus-robot-state": RobotState,
    "bus-robot-state-request": StateRequest,
    "bus-scan-reply": ScanReply,
    "bus-scan-request": ScanRequest,
}

SCHEMA_DIR = Path(__file__).resolve().parent / "jsonschema"


def render_schema(model: type[BaseModel]) -> str:
    """The JSON Schema of ``model`` as stable text: sorted keys, two-space indent, final newline."""
    schema = model.model_json_schema()
    return json.dumps(schema, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def rendered_schemas() -> dict[str, str]:
    """File name (``<name>.json``) → rendered schema text, for every document and message."""
    return {f"{name}.json": render_schema(model) for name, model in (DOCUMENTS | MESSAGES).items()}


def main(directory: Path = SCHEMA_DIR) -> list[Path]:
    """Write every schema file into ``directory``; returns the paths written."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in rendered_schemas().items():
        path = directory / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


if __name__ == "__main__":
    for p in main():
        print(p)
