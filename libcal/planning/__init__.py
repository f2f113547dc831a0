"""Calibration pose planning: collision model, optimal design, the planner."""

from libcal.planning._candidates import physical_poses, uniform_joint_poses
from libcal.planning._cells import PAPER_C_E, PAPER_T_S_B, UR10_C_E, UR10_T_S_B
from libcal.planning._collision import Box, in_collision, seed_cell_obstacles, skeleton_points
from libcal.planning._design import Criterion, criterion_value, select_design, travel_order
from libcal.planning._planner import (
    MIN_POSES_6R,
    POSE_MARGIN,
    PosePlan,
    min_poses,
    plan_poses,
    predicted_holdout_rms,
)
from libcal.planning._setup import (
    BUILTIN_SETUPS,
    GENERIC_C_E,
    CellSetup,
    default_setup,
    generic_setup,
    scanner_looking_at,
    seed_setup,
    ur10_setup,
)

__all__ = [
    "BUILTIN_SETUPS",
    "GENERIC_C_E",
    "MIN_POSES_6R",
    "PAPER_C_E",
    "PAPER_T_S_B",
    "POSE_MARGIN",
    "UR10_C_E",
    "UR10_T_S_B",
    "Box",
    "CellSetup",
    "Criterion",
    "PosePlan",
    "criterion_value",
    "default_setup",
    "generic_setup",
    "in_collision",
    "min_poses",
    "physical_poses",
    "plan_poses",
    "predicted_holdout_rms",
    "scanner_looking_at",
    "seed_cell_obstacles",
    "seed_setup",
    "select_design",
    "skeleton_points",
    "travel_order",
    "uniform_joint_poses",
    "ur10_setup",
]
