"""What the cell does with files, as plain functions over libcal: simulate, calibrate, evaluate.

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
from services.workflows.simulate import (
    POSE_SETS,
    ROBOTS,
    SimulatedRun,
    SimulationSettings,
    simulate,
)

__all__ = [
    "METHODS",
    "POSE_SETS",
    "ROBOTS",
    "Evaluation",
    "MethodFigures",
    "SimulatedRun",
    "SimulationSettings",
    "calibrate",
    "compare_methods",
    "controller_mismatch",
    "evaluate",
    "prior_model",
    "simulate",
]
