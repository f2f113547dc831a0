"""Calibration pose planning: collision model, optimal design, the planner."""

from libcal.planning._collision import Box, in_collision, seed_cell_obstacles, skeleton_points
from libcal.planning._design import Criterion, criterion_value, select_design, travel_order
from libcal.planning._planner import PosePlan, plan_poses, predicted_holdout_rms

__all__ = [
    "Box",
    "Criterion",
    "PosePlan",
    "criterion_value",
    "in_collision",
    "plan_poses",
    "predicted_holdout_rms",
    "seed_cell_obstacles",
    "select_design",
    "skeleton_points",
    "travel_order",
]
