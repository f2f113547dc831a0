"""Exports of a calibration: the DH table, a URDF (ROS-Industrial names), a calibration overlay for
a vendor support package's URDF, and corrected robot targets."""

from libcal.export._dh_table import dh_delta_max, dh_table_csv
from libcal.export._overlay import UrdfJoint, calibration_overlay, overlay_xacro, overlay_yaml
from libcal.export._targets import CONFIGURATION_OUTCOMES, CorrectedTargets, correct_targets
from libcal.export._urdf import (
    DEFAULT_JOINT_EFFORT,
    DEFAULT_JOINT_VELOCITY,
    cell_urdf,
    joint_velocities,
    urdf_origin,
    urdf_rpy,
)

__all__ = [
    "CONFIGURATION_OUTCOMES",
    "DEFAULT_JOINT_EFFORT",
    "DEFAULT_JOINT_VELOCITY",
    "CorrectedTargets",
    "UrdfJoint",
    "calibration_overlay",
    "cell_urdf",
    "correct_targets",
    "dh_delta_max",
    "dh_table_csv",
    "joint_velocities",
    "overlay_xacro",
    "overlay_yaml",
    "urdf_origin",
    "urdf_rpy",
]
