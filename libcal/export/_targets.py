"""Target correction for controllers that cannot take new DH values (RoboDK's "target filtering")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_batch
from libcal.kinematics import RobotModel, forward_kinematics, inverse_kinematics


@dataclass(frozen=True)
class CorrectedTargets:
    """Targets that the controller, running its nominal model, must be sent.

    Attributes
    ----------
    q : (N, n) joint targets that put the *calibrated* flange on the desired poses, rad.
    T_B_E_command : (N, 4, 4) the same targets as flange poses of the controller's nominal model
        (what to send as Cartesian targets), mm.
    reachable : (N,) bool — a solution inside the joint limits was found.
    position_error : (N,) mm, remaining flange distance on the calibrated model.
    """

    q: FloatArray
    T_B_E_command: FloatArray
    reachable: np.ndarray
    position_error: FloatArray


def correct_targets(
    calibrated: RobotModel,
    nominal: RobotModel,
    T_B_E: FloatArray,
    *,
    q_near: FloatArray | None = None,
) -> CorrectedTargets:
    """Correct desired flange poses ``T_B_E`` ``(N, 4, 4)`` mm for the robot's true kinematics.

    Numerical inverse kinematics of ``calibrated`` seeded by the closed-form solution of
    ``nominal`` (see :func:`libcal.kinematics.inverse_kinematics`); unreachable targets are
    reported in ``reachable``, never silently clipped.
    """
    targets = as_batch(T_B_E, (4, 4), "T_B_E")
    sol = inverse_kinematics(calibrated, targets, nominal=nominal, q_near=q_near)
    return CorrectedTargets(
        q=sol.q,
        T_B_E_command=forward_kinematics(nominal, sol.q),
        reachable=sol.converged,
        position_error=sol.position_error,
    )
