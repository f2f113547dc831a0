"""Files of grindcell: documents of ``schemas`` ↔ libcal objects, atomic writes, named errors."""

from typing import TYPE_CHECKING

from schemas._lazy import lazy_exports

if TYPE_CHECKING:
    from services.io._cell import cell_from_spec, cell_to_spec, robot_from_spec, robot_to_spec
    from services.io._dataset import (
        DOCUMENT_FIXES,
        CalibrationData,
        check_plausible,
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
    from services.io._flange_poses import (
        FlangeConvention,
        fanuc_wpr_to_matrix,
        flange_poses,
        kuka_abc_to_matrix,
        matrix_to_fanuc_wpr,
        matrix_to_kuka_abc,
        matrix_to_quaternion,
        quaternion_to_matrix,
    )
    from services.io._measurements_csv import (
        CSV_FIXES,
        AngleUnit,
        ColumnUse,
        LengthUnit,
        MeasurementImport,
        check_measurements,
        read_measurements,
    )
    from services.io._plan import PlanData, load_plan, plan_from_document, plan_to_document
    from services.io._result import (
        fit_check_record,
        load_result,
        result_content_sha256,
        result_from_document,
        result_to_document,
        result_with,
    )
    from services.io._robots import load_robot_file, resolve_robot
    from services.io._scan_dataset import (
        ScanData,
        clouds_folder,
        has_clouds,
        load_scan_dataset,
        save_scan_dataset,
        scans_from_dataset,
        scans_to_dataset,
    )
    from services.io._setup import (
        box_from_spec,
        load_setup,
        setup_from_document,
        setup_to_document,
        volume_from_spec,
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
    from services.io.pointclouds import CLOUD_FORMATS, CLOUD_SUFFIXES, CloudFormat, read_cloud, write_cloud
else:
    lazy_exports(__name__, __file__)

__all__ = [
    "CLOUD_FORMATS",
    "CLOUD_SUFFIXES",
    "CSV_FIXES",
    "DOCUMENT_FIXES",
    "AngleUnit",
    "CalibrationData",
    "CloudFormat",
    "ColumnUse",
    "DocumentError",
    "FlangeConvention",
    "LengthUnit",
    "MeasurementImport",
    "PlanData",
    "ScanData",
    "TargetPoses",
    "about_file",
    "acceptance_record",
    "box_from_spec",
    "canonical_sha256",
    "cell_from_spec",
    "cell_to_spec",
    "check_measurements",
    "check_plausible",
    "clouds_folder",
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
    "fanuc_wpr_to_matrix",
    "figures_to_spec",
    "fit_check_record",
    "flange_poses",
    "format_json",
    "has_clouds",
    "holdout_record",
    "kuka_abc_to_matrix",
    "load_dataset",
    "load_document",
    "load_plan",
    "load_result",
    "load_robot_file",
    "load_scan_dataset",
    "load_setup",
    "load_thresholds",
    "load_truth",
    "matrix_to_fanuc_wpr",
    "matrix_to_kuka_abc",
    "matrix_to_quaternion",
    "plan_from_document",
    "plan_to_document",
    "poses_from_xyz_quat",
    "poses_to_xyz_quat",
    "quaternion_to_matrix",
    "read_cloud",
    "read_document",
    "read_json",
    "read_measurements",
    "read_targets",
    "recheck_report",
    "resolve_robot",
    "result_content_sha256",
    "result_from_document",
    "result_to_document",
    "result_with",
    "robot_from_spec",
    "robot_to_spec",
    "save_document",
    "save_scan_dataset",
    "scans_from_dataset",
    "scans_to_dataset",
    "setup_from_document",
    "setup_to_document",
    "thresholds_from_spec",
    "thresholds_to_spec",
    "truth_to_document",
    "volume_from_spec",
    "write_cloud",
    "write_corrected",
    "write_json",
    "write_text",
]
