"""Grinding-path transformation (seed eq. 1): waypoints in {W} → flange targets → joint targets → outputs."""

from libcal.path._abb import abb_quaternion_to_matrix, confdata, matrix_to_abb_quaternion
from libcal.path._check_views import CheckViews, plan_check_views, waypoint_clampings
from libcal.path._export import path_to_csv, path_to_dict, rapid_module
from libcal.path._joints import (
    IRB6650S_JOINT_SPEEDS,
    PROBLEM_KINDS,
    JointPath,
    PathProblem,
    plan_joint_path,
)
from libcal.path._targets import flange_targets
from libcal.path._tool import T_T_P_CONTACT, default_belt_frame, tool_in_base

__all__ = [
    "IRB6650S_JOINT_SPEEDS",
    "PROBLEM_KINDS",
    "T_T_P_CONTACT",
    "CheckViews",
    "JointPath",
    "PathProblem",
    "abb_quaternion_to_matrix",
    "confdata",
    "default_belt_frame",
    "flange_targets",
    "matrix_to_abb_quaternion",
    "path_to_csv",
    "path_to_dict",
    "plan_check_views",
    "plan_joint_path",
    "rapid_module",
    "tool_in_base",
    "waypoint_clampings",
]
