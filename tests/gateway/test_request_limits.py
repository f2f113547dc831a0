"""The submit-time limits of the gateway's request bodies are the solver's and the planner's own
(issue 14: ``plan: 10`` was accepted though the planner needs 12; poses of 1e6 rad were stored)."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from libcal.blade import AVIATION_SPEC, MAX_RASTER_WAYPOINTS, raster_path, raster_waypoint_count
from libcal.planning import MIN_POSES_6R, plan_poses
from libcal.robots import available_robots
from libcal.simulation import paper_cell
from libcal.volume import MeasurementVolume
from services.gateway.api_models import MAX_JOINT_TARGET_RAD, CalibrationJobCreate
from services.io import resolve_robot

JOB = {"job_order": "WO-1", "equipment": "CELL-03"}


def test_the_planner_refuses_one_pose_fewer_than_the_gateway_asks_for() -> None:
    nominal = paper_cell()[1]
    assert MIN_POSES_6R == 13
    with pytest.raises(ValueError, match=f"plan at least {MIN_POSES_6R}"):
        plan_poses(nominal, MeasurementVolume(), MIN_POSES_6R - 1, np.random.default_rng(0), n_candidates=300)
    with pytest.raises(ValidationError, match=f"greater than or equal to {MIN_POSES_6R}"):
        CalibrationJobCreate.model_validate({**JOB, "plan": MIN_POSES_6R - 1})
    assert CalibrationJobCreate.model_validate({**JOB, "plan": MIN_POSES_6R}).plan == MIN_POSES_6R


@pytest.mark.parametrize("robot", available_robots())
def test_every_built_in_robots_joint_range_lies_within_the_request_bound(robot: str) -> None:
    limits = resolve_robot(robot).joint_limits
    assert np.all(np.abs(limits) <= MAX_JOINT_TARGET_RAD + 1e-12), limits


def test_joint_targets_past_the_bound_are_refused() -> None:
    with pytest.raises(ValidationError, match=r"poses\.0\.0"):
        CalibrationJobCreate.model_validate({**JOB, "poses": [[1e6, 0, 0, 0, 0, 0]] * 12})
    ok = CalibrationJobCreate.model_validate({**JOB, "poses": [[MAX_JOINT_TARGET_RAD, 0, 0, 0, 0, 0]] * 12})
    assert ok.poses is not None and ok.poses[0][0] == MAX_JOINT_TARGET_RAD


def test_the_raster_budget_is_the_path_transformers_and_counts_what_is_built() -> None:
    spec = AVIATION_SPEC
    built = raster_path(spec, strips_per_side=2, spacing=5.0)
    assert raster_waypoint_count(spec, strips_per_side=2, spacing=5.0) == len(built.T_W_P)
    for spacing in (1e-300, 5e-324, 0.001):
        with pytest.raises(ValueError, match=rf"at most {MAX_RASTER_WAYPOINTS}"):
            raster_path(spec, spacing=spacing)
