"""The result object every calibration method returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray
from libcal.cell import CellModel
from libcal.identification._identifiability import FixedParameter


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A calibrated cell and the figures that say how far to trust it.

    Attributes
    ----------
    method : ``"identified"``, ``"paper"`` or ``"reference-6"``.
    model : the calibrated :class:`CellModel` (DH table, ``T_S_B``, ``c_E``).
    prior : the model the calibration started from (nominal robot, initial ``T_S_B``).
    parameter_names : all ``4n + 9`` parameter names, in Jacobian column order.
    delta : (4n + 9,) calibrated minus prior: DH mm/rad, ``D_B`` twist (mm, rad) in {B}, c_E mm.
    std : (4n + 9,) one-σ uncertainty of ``delta``; NaN for parameters not estimated.
    identified : names of the estimated parameters.
    fixed : the parameters held at the prior, each with why.
    correlation : (k, k) correlation matrix of the identified parameters (empty if none).
    rank : numerical rank of the column-scaled Jacobian over all parameters.
    condition_number : of the column-scaled Jacobian over the identified parameters.
    residuals : (N, 3) measured minus predicted centre in {S}, mm, per observation.
    rms : root-mean-square of the residual vector lengths, mm.
    iterations : solver iterations (1 for one-step methods).
    converged : whether the method's own stopping rule was met.
    message : what happened, in words.
    """

    method: str
    model: CellModel
    prior: CellModel
    parameter_names: tuple[str, ...]
    delta: FloatArray
    std: FloatArray
    identified: tuple[str, ...]
    fixed: tuple[FixedParameter, ...]
    correlation: FloatArray
    rank: int
    condition_number: float
    residuals: FloatArray
    rms: float
    iterations: int
    converged: bool
    message: str

    @property
    def residual_norms(self) -> FloatArray:
        """Per-observation residual lengths ``(N,)`` mm."""
        return np.asarray(np.linalg.norm(self.residuals, axis=1))
