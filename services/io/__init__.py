"""Files of grindcell: documents of ``schemas`` ↔ libcal objects, atomic writes, named errors."""

from services.io._cell import cell_from_spec, cell_to_spec, robot_from_spec, robot_to_spec
from services.io._dataset import (
    CalibrationData,
    data_to_dataset,
    dataset_to_data,
    default_ids,
    load_dataset,
)
from services.io._documents import (
    create_document,
    document_data,
    load_document,
    read_document,
    save_document,
)
from services.io._errors import DocumentError, about_file, describe_validation_error
from services.io._files import (
    canonical_sha256,
    create_json,
    create_text,
    format_json,
    read_json,
    write_json,
    write_text,
)
from services.io._plan import PlanData, load_plan, plan_from_document, plan_to_document
from services.io._result import (
    load_result,
    result_content_sha256,
    result_from_document,
    result_to_document,
    result_with,
)
from services.io._targets import (
    TargetPoses,
    corrected_csv,
    poses_from_xyz_quat,
    poses_to_xyz_quat,
    read_targets,
    write_corrected,
)
from services.io._truth import load_truth, truth_to_document
from services.io._verification import (
    acceptance_record,
    comparison_report,
    figures_to_spec,
    holdout_record,
    load_thresholds,
    recheck_report,
    thresholds_from_spec,
    thresholds_to_spec,
)

__all__ = [
    "CalibrationData",
    "DocumentError",
    "PlanData",
    "TargetPoses",
    "about_file",
    "acceptance_record",
    "canonical_sha256",
    "cell_from_spec",
    "cell_to_spec",
    "comparison_report",
    "corrected_csv",
    "create_document",
    "create_json",
    "create_text",
    "data_to_dataset",
    "dataset_to_data",
    "default_ids",
    "describe_validation_error",
    "document_data",
    "figures_to_spec",
    "format_json",
    "holdout_record",
    "load_dataset",
    "load_document",
    "load_plan",
    "load_result",
    "load_thresholds",
    "load_truth",
    "plan_from_document",
    "plan_to_document",
    "poses_from_xyz_quat",
    "poses_to_xyz_quat",
    "read_document",
    "read_json",
    "read_targets",
    "recheck_report",
    "result_content_sha256",
    "result_from_document",
    "result_to_document",
    "result_with",
    "robot_from_spec",
    "robot_to_spec",
    "save_document",
    "thresholds_from_spec",
    "thresholds_to_spec",
    "truth_to_document",
    "write_corrected",
    "write_json",
    "write_text",
]
