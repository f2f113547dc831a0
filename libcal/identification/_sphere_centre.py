"""The sphere-centre observation: one scan's fitted centre in {S} (today the only observation type).

An observation type is one module like this one: from a cell model and the observations it gives
the residuals (measured minus predicted, ``(N, k)``) and their Jacobian over the model's
:class:`libcal.parameters.ParameterSet` (``(N, k, P)``), optionally whitened by per-observation
inverse Cholesky factors. The solver (:mod:`libcal.identification._identified`) stacks whatever
these functions return; a second observation type (e.g. a measured flange orientation) is a second
module with the same two functions.
"""

from __future__ import annotations

import numpy as np

from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.identification._data import Observations
from libcal.kinematics import sphere_centre_jacobian


def centre_residuals(model: CellModel, obs: Observations) -> tuple[FloatArray, FloatArray]:
    """Residuals ``c_S,measured − c_S(model)`` ``(N, 3)`` mm and their Jacobian ``(N, 3, P)``."""
    pred, J = sphere_centre_jacobian(model.robot, obs.q, model.T_S_B, model.c_E)
    return obs.centres_S - pred, J


def whitened_centre_residuals(
    model: CellModel, obs: Observations, chol_inv: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Residuals (N, 3), whitened residuals (3N,) and whitened Jacobian (3N, P).

    ``chol_inv`` (N, 3, 3) are the inverse Cholesky factors of the centres' covariances (None:
    unweighted, the residuals as they are).
    """
    return whiten(*centre_residuals(model, obs), chol_inv)


def whiten(
    r: FloatArray, J: FloatArray, chol_inv: FloatArray | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`whitened_centre_residuals` of residuals ``r`` (N, 3) and Jacobian ``J`` (N, 3, P)."""
    if chol_inv is not None:
        # Stacked matmul: half the time of the same einsum over (N, 3, 3) × (N, 3, P).
        return (
            r,
            (chol_inv @ r[:, :, None]).reshape(-1),
            (chol_inv @ J).reshape(-1, J.shape[2]),
        )
    return r, r.reshape(-1), J.reshape(-1, J.shape[2])


def centre_joint_jacobian(model: CellModel, q: FloatArray) -> FloatArray:
    """``∂c_S/∂q`` ``(N, 3, n)`` mm/rad: the θ columns of the centre Jacobian (θ_i = ±q_i + offset)."""
    return joint_columns(model, sphere_centre_jacobian(model.robot, q, model.T_S_B, model.c_E)[1])


def joint_columns(model: CellModel, J: FloatArray) -> FloatArray:
    """:func:`centre_joint_jacobian` from the centre Jacobian ``J`` (N, 3, P) at ``model``."""
    thetas = model.parameters.indices([f"theta{i + 1}" for i in range(model.robot.n_joints)])
    return np.asarray(J[:, :, thetas] * model.robot.direction)


class Evaluations:
    """:func:`centre_residuals` of one set of observations, remembered for the last few models.

    A calibration asks for the residuals and Jacobian at the same model several times (the
    solver's last step, then the outlier test, the weighting, the result); the kinematics are
    evaluated once per model. Models are matched by identity (they are immutable; every update
    is a new object), so a hit returns exactly what the evaluation returned.
    """

    #: Models remembered (the solver's current and trial models, and the caller's).
    SIZE = 4

    def __init__(self, obs: Observations) -> None:
        self.obs = obs
        self._raw: list[tuple[CellModel, FloatArray, FloatArray]] = []
        self.evaluated = 0

    def raw(self, model: CellModel) -> tuple[FloatArray, FloatArray]:
        """Residuals (N, 3) mm and Jacobian (N, 3, P) at ``model``."""
        for m, r, J in self._raw:
            if m is model:
                return r, J
        r, J = centre_residuals(model, self.obs)
        self.evaluated += 1
        self._raw = [*self._raw[-(self.SIZE - 1) :], (model, r, J)]
        return r, J

    def whitened(
        self, model: CellModel, chol_inv: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:func:`whitened_centre_residuals` at ``model``."""
        return whiten(*self.raw(model), chol_inv)
