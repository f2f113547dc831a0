"""What the cell does with files, as plain functions over libcal: simulate, plan, calibrate,
evaluate, verify, re-check, compare, export.

The ``grindcell`` command and, later, the services call these; they print nothing and read no
files themselves.
"""

from typing import TYPE_CHECKING

from schemas._lazy import lazy_exports

if TYPE_CHECKING:
    from services.workflows.calibrate import (
        METHODS,
        calibrate,
        controller_mismatch,
        prior_model,
    )
    from services.workflows.compare import MethodFigures, compare_methods
    from services.workflows.evaluate import Evaluation, evaluate
    from services.workflows.export import (
        EXPORT_FORMATS,
        ExportFormat,
        correct,
        corrected_confdata,
        export_text,
        ros_overlay,
    )
    from services.workflows.fit_check import (
        DEFAULT_CENTRE_SIGMA,
        DEFAULT_REPEATABILITY,
        FitVerdict,
        expected_sigma,
        judge_fit,
        scan_centre_cov,
    )
    from services.workflows.lifecycle import compare_results, recheck_data, workspace_poses
    from services.workflows.plan import DEFAULT_PLAN_SIGMA, PlannedCell, PlanSettings, plan_cell
    from services.workflows.precision import (
        MAX_ANGLE_SIGMA,
        MAX_LENGTH_SIGMA,
        PoseCheck,
        SigmaLimits,
        check_poses,
        result_warnings,
    )
    from services.workflows.scan_simulation import (
        BAD_SCAN_KINDS,
        ScanSettings,
        SimulatedScans,
        simulate_scans,
    )
    from services.workflows.scans import (
        HAND_EYE_ONLY,
        PAPER_IV_A,
        FittedScans,
        PaperRow,
        ScanCalibrationRun,
        calibrate_scans,
        centre_data,
        fit_dataset_scans,
        hand_eye_only,
        paper_rows,
        rejection_lines,
        scan_metrics,
    )
    from services.workflows.setups import (
        BUILTIN_SETUPS,
        ROBOT_HELP,
        TRUE_DH_ERRORS,
        RobotCell,
        SetupChanges,
        check_setup,
        default_setup,
        make_setup,
        resolve_cell,
        true_robot,
    )
    from services.workflows.simulate import (
        POSE_SETS,
        SimulatedRun,
        SimulationSettings,
        simulate,
    )
    from services.workflows.verify import Verification, verify
else:
    lazy_exports(__name__, __file__)

__all__ = [
    "BAD_SCAN_KINDS",
    "BUILTIN_SETUPS",
    "DEFAULT_CENTRE_SIGMA",
    "DEFAULT_PLAN_SIGMA",
    "DEFAULT_REPEATABILITY",
    "EXPORT_FORMATS",
    "HAND_EYE_ONLY",
    "MAX_ANGLE_SIGMA",
    "MAX_LENGTH_SIGMA",
    "METHODS",
    "PAPER_IV_A",
    "POSE_SETS",
    "ROBOT_HELP",
    "TRUE_DH_ERRORS",
    "Evaluation",
    "ExportFormat",
    "FitVerdict",
    "FittedScans",
    "MethodFigures",
    "PaperRow",
    "PlanSettings",
    "PlannedCell",
    "PoseCheck",
    "RobotCell",
    "ScanCalibrationRun",
    "ScanSettings",
    "SetupChanges",
    "SigmaLimits",
    "SimulatedRun",
    "SimulatedScans",
    "SimulationSettings",
    "Verification",
    "calibrate",
    "calibrate_scans",
    "centre_data",
    "check_poses",
    "check_setup",
    "compare_methods",
    "compare_results",
    "controller_mismatch",
    "correct",
    "corrected_confdata",
    "default_setup",
    "evaluate",
    "expected_sigma",
    "export_text",
    "fit_dataset_scans",
    "hand_eye_only",
    "judge_fit",
    "make_setup",
    "paper_rows",
    "plan_cell",
    "prior_model",
    "recheck_data",
    "rejection_lines",
    "resolve_cell",
    "result_warnings",
    "ros_overlay",
    "scan_centre_cov",
    "scan_metrics",
    "simulate",
    "simulate_scans",
    "true_robot",
    "verify",
    "workspace_poses",
]
