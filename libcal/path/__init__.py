"""Grinding-path transformation (seed eq. 1): waypoints in {W} → flange targets → joint targets →
robot programs (one target model, :class:`RobotProgram`; writers for ABB RAPID, KUKA KRL and CSV)."""

from libcal.path._abb import abb_quaternion_to_matrix, confdata, matrix_to_abb_quaternion
from libcal.path._check_views import CheckViews, plan_check_views, waypoint_clampings
from libcal.path._export import path_to_csv, path_to_dict
from libcal.path._joints import (
    IRB6650S_JOINT_SPEEDS,
    PROBLEM_KINDS,
    JointPath,
    PathProblem,
    plan_joint_path,
)
from libcal.path._krl import krl_program
from libcal.path._kuka import kuka_abc_to_matrix, matrix_to_kuka_abc
from libcal.path._program import MOVE_KINDS, RobotProgram, grinding_program
from libcal.path._program_csv import PROGRAM_CSV_COLUMNS, program_csv
from libcal.path._rapid import RAPID_MODES, rapid_program
from libcal.path._scan_poses import NOMINAL_STANDOFF, blade_scan_poses, nominal_blade_clamping
from libcal.path._targets import flange_targets
from libcal.path._tool import T_T_P_CONTACT, default_belt_frame, tool_in_base

__all__ = [
    "IRB6650S_JOINT_SPEEDS",
    "MOVE_KINDS",
    "NOMINAL_STANDOFF",
    "PROBLEM_KINDS",
    "PROGRAM_CSV_COLUMNS",
    "RAPID_MODES",
    "T_T_P_CONTACT",
    "CheckViews",
    "JointPath",
    "PathProblem",
    "RobotProgram",
    "abb_quaternion_to_matrix",
    "blade_scan_poses",
    "confdata",
    "default_belt_frame",
    "flange_targets",
    "grinding_program",
    "krl_program",
    "kuka_abc_to_matrix",
    "matrix_to_abb_quaternion",
    "matrix_to_kuka_abc",
    "nominal_blade_clamping",
    "path_to_csv",
    "path_to_dict",
    "plan_check_views",
    "plan_joint_path",
    "program_csv",
    "rapid_program",
    "tool_in_base",
    "waypoint_clampings",
]
