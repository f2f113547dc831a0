"""Held-out figures of a calibration: predicted against reference sphere centres in {S}."""

from __future__ import annotations

from dataclasses import dataclass

from libcal import FloatArray
from libcal.identification import CalibrationResult
from libcal.verification import PredictionFigures, prediction_figures
from services.workflows._checks import require_same_robot


@dataclass(frozen=True)
class Evaluation:
    """Figures (mm) of the calibrated model and of its prior on the same poses.

    ``reference`` says what the predictions were compared with: ``"measured"`` centres (a real
    cell: the figures include the measurement noise) or ``"true"`` centres (simulation only).
    """

    reference: str
    calibrated: PredictionFigures
    prior: PredictionFigures


def evaluate(result: CalibrationResult, q: FloatArray, centres_S: FloatArray, reference: str) -> Evaluation:
    """Figures of ``result``'s model and prior at joint readings ``q`` ``(N, n)`` rad.

    ``centres_S`` ``(N, 3)`` mm are the reference centres in {S}, of kind ``reference``.
    """
    require_same_robot(result, q, "q")
    return Evaluation(
        reference=reference,
        calibrated=prediction_figures(result.model, q, centres_S),
        prior=prediction_figures(result.prior, q, centres_S),
    )
