"""Files of grindcell: documents of ``schemas`` ↔ libcal objects, atomic writes, named errors."""

from services.io._cell import cell_from_spec, cell_to_spec, robot_from_spec, robot_to_spec
from services.io._dataset import (
    CalibrationData,
    data_to_dataset,
    dataset_to_data,
    default_ids,
    load_dataset,
)
from services.io._documents import load_document, read_document, save_document
from services.io._errors import DocumentError, about_file, describe_validation_error
from services.io._files import canonical_sha256, read_json, write_json
from services.io._result import load_result, result_from_document, result_to_document
from services.io._truth import load_truth, truth_to_document

__all__ = [
    "CalibrationData",
    "DocumentError",
    "about_file",
    "canonical_sha256",
    "cell_from_spec",
    "cell_to_spec",
    "data_to_dataset",
    "dataset_to_data",
    "default_ids",
    "describe_validation_error",
    "load_dataset",
    "load_document",
    "load_result",
    "load_truth",
    "read_document",
    "read_json",
    "result_from_document",
    "result_to_document",
    "robot_from_spec",
    "robot_to_spec",
    "save_document",
    "truth_to_document",
    "write_json",
]
