"""Sphere fitting of criterion-sphere scans: algebraic, geometric and robust, with quality verdicts.

All lengths in mm, angles in rad; results are in the frame of the input points.
"""

from libcal.fitting._algebraic import AlgebraicMethod, AlgebraicSphere, fit_sphere_algebraic
from libcal.fitting._bound import CentreBound, centre_covariance_bound, centre_crb
from libcal.fitting._fit import fit_sphere
from libcal.fitting._geometric import GeometricSphere, refine_sphere
from libcal.fitting._noise import ScannerNoise
from libcal.fitting._quality import SphereAcceptance, SphereFit, cap_half_angle

__all__ = [
    "AlgebraicMethod",
    "AlgebraicSphere",
    "CentreBound",
    "GeometricSphere",
    "ScannerNoise",
    "SphereAcceptance",
    "SphereFit",
    "cap_half_angle",
    "centre_covariance_bound",
    "centre_crb",
    "fit_sphere",
    "fit_sphere_algebraic",
    "refine_sphere",
]
