"""Calibration methods: the seed paper's one step, the TCP-style reference [6], and ``identified``."""

from libcal.identification._data import Observations
from libcal.identification._identifiability import (
    FixedParameter,
    Identifiability,
    analyse_identifiability,
)
from libcal.identification._identified import calibrate_identified, parameter_groups
from libcal.identification._initial import initial_scanner_pose, mean_centre_in_flange
from libcal.identification._result import CalibrationResult

__all__ = [
    "CalibrationResult",
    "FixedParameter",
    "Identifiability",
    "Observations",
    "analyse_identifiability",
    "calibrate_identified",
    "initial_scanner_pose",
    "mean_centre_in_flange",
    "parameter_groups",
]
