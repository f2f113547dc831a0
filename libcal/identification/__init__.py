"""Calibration methods: the seed paper's one step, the TCP-style reference [6], and ``identified``."""

from libcal.identification._choice import choose_parameters, parameter_groups, preference_order
from libcal.identification._data import Observations
from libcal.identification._identifiability import (
    FixedParameter,
    Identifiability,
    analyse_identifiability,
)
from libcal.identification._identified import (
    RobustLoss,
    calibrate_identified,
    halves_pairs,
    linear_initial_model,
)
from libcal.identification._initial import initial_scanner_pose, mean_centre_in_flange
from libcal.identification._outliers import OUTLIER_ALPHA, OUTLIER_CHI2, TUKEY_C, PoseOutlier
from libcal.identification._paper import calibrate_paper
from libcal.identification._plausibility import (
    DEGREES_FACTOR,
    LIMIT_TOLERANCE_RAD,
    METRES_FACTOR,
    MIN_FLANGE_SPREAD_MM,
    Implausible,
    plausibility_findings,
)
from libcal.identification._precision import (
    ParameterPrecision,
    SigmaWarning,
    is_angle,
    predict_precision,
    sigma_warnings,
)
from libcal.identification._reference6 import calibrate_reference6
from libcal.identification._result import CalibrationResult
from libcal.identification._scans import (
    MIN_ACCEPTED_SCANS,
    ScanCalibration,
    ScanFits,
    ScanRejection,
    calibrate_from_scans,
    fit_scans,
)
from libcal.identification._weighting import CentreNoise, ComponentEstimate

__all__ = [
    "DEGREES_FACTOR",
    "LIMIT_TOLERANCE_RAD",
    "METRES_FACTOR",
    "MIN_ACCEPTED_SCANS",
    "MIN_FLANGE_SPREAD_MM",
    "OUTLIER_ALPHA",
    "OUTLIER_CHI2",
    "TUKEY_C",
    "CalibrationResult",
    "CentreNoise",
    "ComponentEstimate",
    "FixedParameter",
    "Identifiability",
    "Implausible",
    "Observations",
    "ParameterPrecision",
    "PoseOutlier",
    "RobustLoss",
    "ScanCalibration",
    "ScanFits",
    "ScanRejection",
    "SigmaWarning",
    "analyse_identifiability",
    "calibrate_from_scans",
    "calibrate_identified",
    "calibrate_paper",
    "calibrate_reference6",
    "choose_parameters",
    "fit_scans",
    "halves_pairs",
    "initial_scanner_pose",
    "is_angle",
    "linear_initial_model",
    "mean_centre_in_flange",
    "parameter_groups",
    "plausibility_findings",
    "predict_precision",
    "preference_order",
    "sigma_warnings",
]
