"""Simulation of a calibration cell: true cells, noise, synthetic sensors and the truth they measure.

Nothing here runs in production: the candidate poses the planner draws are
:func:`libcal.planning.physical_poses` and :func:`~libcal.planning.uniform_joint_poses`; the blade's
nominal clamping and scan views are :func:`libcal.path.nominal_blade_clamping` and
:func:`~libcal.path.blade_scan_poses` (``tests/test_layering.py`` keeps production modules off
this package).
"""

from libcal.noise import repeatability_sigma
from libcal.planning._cells import PAPER_C_E, PAPER_T_S_B, UR10_C_E, UR10_T_S_B
from libcal.simulation._blade_scan import (
    BLADE_SCAN_VOLUME,
    BladeScan,
    BladeScanner,
    belt_occluder,
    clamp_fixture,
    clamping_error,
    random_clamping,
    scan_blade,
)
from libcal.simulation._cells import (
    PAPER_TABLE_II,
    TRUE_DH_ERRORS,
    paper_cell,
    paper_dh_errors,
    random_dh_errors,
    true_robot,
    ur10_cell,
)
from libcal.simulation._measurements import add_gross_errors, measure_centres
from libcal.simulation._poses import (
    equal_posture_pairs,
    equal_posture_partners,
    physical_equal_posture_pairs,
)
from libcal.simulation._profiles import joint_sweep, scan_profiles, simulate_sweep, sweep_motion
from libcal.simulation._scanner import (
    LaserScanner,
    ScanCloud,
    ScanLabel,
    SphereTarget,
    scan_area,
    scan_sweep,
)

__all__ = [
    "BLADE_SCAN_VOLUME",
    "PAPER_C_E",
    "PAPER_TABLE_II",
    "PAPER_T_S_B",
    "TRUE_DH_ERRORS",
    "UR10_C_E",
    "UR10_T_S_B",
    "BladeScan",
    "BladeScanner",
    "LaserScanner",
    "ScanCloud",
    "ScanLabel",
    "SphereTarget",
    "add_gross_errors",
    "belt_occluder",
    "clamp_fixture",
    "clamping_error",
    "equal_posture_pairs",
    "equal_posture_partners",
    "joint_sweep",
    "measure_centres",
    "paper_cell",
    "paper_dh_errors",
    "physical_equal_posture_pairs",
    "random_clamping",
    "random_dh_errors",
    "repeatability_sigma",
    "scan_area",
    "scan_blade",
    "scan_profiles",
    "scan_sweep",
    "simulate_sweep",
    "sweep_motion",
    "true_robot",
    "ur10_cell",
]
