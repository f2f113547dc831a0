"""Robot and cell models ↔ their contracts (the robot-file layout of ``libcal/robots``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from libcal import CellModel, RobotModel
from schemas.cell import CellPose, CellSpec
from schemas.robot import RobotSpec


def pose_fields(model: CellModel) -> dict[str, Any]:
    """``T_S_B`` (4×4 nested list, mm) and ``c_E`` (3 numbers, mm) of ``model`` as plain data."""
    return {"T_S_B": model.T_S_B.tolist(), "c_E": model.c_E.tolist()}


def robot_to_spec(robot: RobotModel) -> RobotSpec:
    """The robot as a :class:`RobotSpec` (full modified-DH table with limits)."""
    return RobotSpec.model_validate(robot.to_dict())


def robot_from_spec(spec: RobotSpec) -> RobotModel:
    """The :class:`RobotModel` of a validated :class:`RobotSpec`."""
    return RobotModel.from_dict(spec.model_dump(mode="json"))


def pose_to_spec(model: CellModel) -> CellPose:
    """``T_S_B`` and ``c_E`` of ``model`` as a :class:`CellPose`."""
    return CellPose.model_validate(pose_fields(model))


def cell_to_spec(model: CellModel) -> CellSpec:
    """The whole cell model (robot, ``T_S_B`` mm, ``c_E`` mm) as a :class:`CellSpec`."""
    return CellSpec.model_validate({"robot": model.robot.to_dict(), **pose_fields(model)})


def cell_from_pose(robot: RobotModel, pose: CellPose) -> CellModel:
    """The :class:`CellModel` of ``robot`` placed by a validated :class:`CellPose`."""
    return CellModel(robot, np.array(pose.T_S_B), np.array(pose.c_E))


def cell_from_spec(spec: CellSpec) -> CellModel:
    """The :class:`CellModel` of a validated :class:`CellSpec`."""
    return cell_from_pose(robot_from_spec(spec.robot), spec)
