"""Comparing two calibrations: parameter deltas with their σ, prediction differences."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from libcal._validation import FloatArray, as_batch
from libcal.identification import CalibrationResult
from libcal.identification._totals import model_delta
from libcal.verification._prediction import PredictionFigures


@dataclass(frozen=True)
class CalibrationComparison:
    """``b`` against ``a``.

    Attributes
    ----------
    parameter_names : all parameter names.
    delta : (P,) b minus a (DH mm/rad; T_S_B twist in a's {B}; c_E mm).
    sigma : (P,) one-σ of the delta, ``sqrt(σ_a² + σ_b²)`` (independent runs); NaN where either
        run did not estimate the parameter.
    z : (P,) ``delta / sigma`` — |z| > 3 is a change beyond the noise.
    predictions : distances between the two models' predicted centres over the workspace poses.
    """

    parameter_names: tuple[str, ...]
    delta: FloatArray
    sigma: FloatArray
    z: FloatArray
    predictions: PredictionFigures


def compare_calibrations(
    a: CalibrationResult, b: CalibrationResult, q_workspace: FloatArray
) -> CalibrationComparison:
    """Compare two calibrations of the same robot over workspace poses ``q_workspace`` ``(N, n)`` rad.

    Parameter deltas are only meaningful where both runs estimated the parameter from the same
    identifiable set; the prediction differences are meaningful always.
    """
    if a.parameter_names != b.parameter_names:
        raise ValueError("b: the two calibrations do not have the same parameters (another robot?)")
    q = as_batch(q_workspace, (a.model.robot.n_joints,), "q_workspace")
    delta = model_delta(a.model, b.model)
    sigma = np.sqrt(a.std**2 + b.std**2)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = delta / sigma
    dist = np.linalg.norm(a.model.predict_centres(q) - b.model.predict_centres(q), axis=1)
    return CalibrationComparison(a.parameter_names, delta, sigma, z, PredictionFigures.from_errors(dist))
