"""Blade registration: scans mapped {S} → {E} with the calibration, matched to the CAD model → ``T_E_W``."""

from libcal.registration._coarse import principal_axes_candidates
from libcal.registration._local import LocalClampings, local_prior_sigma, register_locally
from libcal.registration._mapping import scan_to_flange
from libcal.registration._model import RegistrationModel, prepare_model, principal_axes
from libcal.registration._register import register_points, register_scan
from libcal.registration._result import RegistrationResult, RegistrationSettings

__all__ = [
    "LocalClampings",
    "RegistrationModel",
    "RegistrationResult",
    "RegistrationSettings",
    "local_prior_sigma",
    "prepare_model",
    "principal_axes",
    "principal_axes_candidates",
    "register_locally",
    "register_points",
    "register_scan",
    "scan_to_flange",
]
