"""The calibrated (or true, or nominal) cell: robot DH table, scanner pose ``T_S_B``, sphere ``c_E``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from libcal._validation import FloatArray, as_array, as_batch, as_transform
from libcal.frames import transform_points
from libcal.kinematics import RobotModel, forward_kinematics
from libcal.parameters import POSE_PARAMETER_NAMES, SPHERE_PARAMETER_NAMES, ParameterSet

__all__ = ["POSE_PARAMETER_NAMES", "SPHERE_PARAMETER_NAMES", "CellModel", "prediction_errors"]


@dataclass(frozen=True, eq=False)
class CellModel:
    """What the scanner sees: ``c_S = T_S_B · T_B_E(q; robot) · c_E``.

    Attributes
    ----------
    robot : RobotModel — DH table (nominal, true or calibrated).
    T_S_B : (4, 4) base {B} into scanner {S}, mm.
    c_E : (3,) criterion-sphere centre in the flange frame {E}, mm.
    """

    robot: RobotModel
    T_S_B: FloatArray
    c_E: FloatArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_S_B", as_transform(self.T_S_B, "T_S_B"))
        object.__setattr__(self, "c_E", as_array(self.c_E, (3,), "c_E"))
        self.T_S_B.setflags(write=False)
        self.c_E.setflags(write=False)

    @cached_property
    def parameters(self) -> ParameterSet:
        """The named unknowns (:class:`libcal.parameters.ParameterSet`): ``4n + t`` geometry, 6, 3."""
        return ParameterSet.of_robot(self.robot)

    def parameter_names(self) -> list[str]:
        """Names of the ``4n + t + 9`` model parameters in Jacobian column order (t tilts β)."""
        return list(self.parameters.names)

    def T_S_E(self, q: FloatArray) -> FloatArray:
        """Flange poses in the scanner frame ``(N, 4, 4)`` for joint readings ``q`` ``(N, n)`` rad."""
        return self.T_S_B @ forward_kinematics(self.robot, q)

    def predict_centres(self, q: FloatArray) -> FloatArray:
        """Sphere centres in {S} ``(N, 3)`` mm for joint readings ``q`` ``(N, n)`` or ``(n,)`` rad."""
        q = as_batch(q, (self.robot.n_joints,), "q")
        return transform_points(self.T_S_E(q), self.c_E)

    def updated(self, step: FloatArray) -> CellModel:
        """The model moved by ``step`` ``(4n + t + 9,)``.

        DH and β added, ``T_S_B ← T_S_B·exp(D_B)``, c_E added.
        """
        parts = self.parameters.unpack(as_array(step, (self.robot.n_kinematic + 9,), "step"))
        T_S_B = self.T_S_B @ _twist_transform(parts["base"])
        c_E = self.c_E + parts["sphere"]
        # The parts are finite (checked above) and T_S_B a product of rotations, so the new model
        # skips __post_init__'s checks (a solver updates its model every iteration) and shares
        # this one's parameter set (the robot's structure is the same).
        T_S_B.setflags(write=False)
        c_E.setflags(write=False)
        new = object.__new__(CellModel)
        object.__setattr__(new, "robot", self.robot.with_kinematic_errors(parts["dh"]))
        object.__setattr__(new, "T_S_B", T_S_B)
        object.__setattr__(new, "c_E", c_E)
        new.__dict__["parameters"] = self.parameters
        return new


def prediction_errors(model: CellModel, q: FloatArray, centres_S: FloatArray) -> FloatArray:
    """Distances (N,) mm between ``model``'s predicted and the given sphere centres ``(N, 3)`` in {S}."""
    q = as_batch(q, (model.robot.n_joints,), "q")
    c = as_array(centres_S, (len(q), 3), "centres_S")
    return np.asarray(np.linalg.norm(model.predict_centres(q) - c, axis=1))


def _twist_transform(twist: FloatArray) -> FloatArray:
    """:func:`libcal.frames.twist_to_transform` of one twist (6,) (mm, rad), in scalar arithmetic:
    the same Rodrigues formula, a tenth of the cost of the batched one for a single motion."""
    tx, ty, tz, x, y, z = (float(v) for v in twist)
    theta2 = x * x + y * y + z * z
    theta = math.sqrt(theta2)
    if theta < 1e-8:
        a, b = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0
    else:
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    # I + a K + b K², K = skew(x, y, z): K² = v vᵀ − θ² I.
    return np.array(
        [
            [1.0 + b * (x * x - theta2), b * x * y - a * z, b * x * z + a * y, tx],
            [b * x * y + a * z, 1.0 + b * (y * y - theta2), b * y * z - a * x, ty],
            [b * x * z - a * y, b * y * z + a * x, 1.0 + b * (z * z - theta2), tz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
