"""What the cell does with files, as plain functions over libcal: simulate, plan, calibrate,
evaluate, verify, re-check, compare, export.

The ``grindcell`` command and, later, the services call these; they print nothing and read no
files themselves.
"""

from services.workflows.calibrate import (
    METHODS,
    calibrate,
    controller_mismatch,
    prior_model,
)
from services.workflows.compare import MethodFigures, compare_methods
from services.workflows.evaluate import Evaluation, evaluate
from services.workflows.export import EXPORT_FORMATS, ExportFormat, correct, export_text
from services.workflows.lifecycle import compare_results, recheck_data, workspace_poses
from services.workflows.plan import DEFAULT_PLAN_SIGMA, PlannedCell, PlanSettings, plan_cell, seed_cell
from services.workflows.simulate import (
    POSE_SETS,
    ROBOTS,
    SimulatedRun,
    SimulationSettings,
    simulate,
)
from services.workflows.verify import Verification, verify

__all__ = [
    "DEFAULT_PLAN_SIGMA",
    "EXPORT_FORMATS",
    "METHODS",
    "POSE_SETS",
    "ROBOTS",
    "Evaluation",
    "ExportFormat",
    "MethodFigures",
    "PlanSettings",
    "PlannedCell",
    "SimulatedRun",
    "SimulationSettings",
    "Verification",
    "calibrate",
    "compare_methods",
    "compare_results",
    "controller_mismatch",
    "correct",
    "evaluate",
    "export_text",
    "plan_cell",
    "prior_model",
    "recheck_data",
    "seed_cell",
    "simulate",
    "verify",
    "workspace_poses",
]
