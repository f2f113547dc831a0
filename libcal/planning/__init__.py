"""Calibration pose planning: collision model, optimal design, the planner."""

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
    "POSE_MARGIN",
    "Box",
    "CellSetup",
    "Criterion",
    "PosePlan",
    "criterion_value",
    "default_setup",
    "generic_setup",
    "in_collision",
    "min_poses",
    "plan_poses",
    "predicted_holdout_rms",
    "scanner_looking_at",
    "seed_cell_obstacles",
    "seed_setup",
    "select_design",
    "skeleton_points",
    "travel_order",
    "ur10_setup",
]
