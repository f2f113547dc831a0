"""Verification of a calibration: held-out prediction figures and their information limit."""

from libcal.verification._prediction import (
    PredictionFigures,
    prediction_crb_rms,
    prediction_figures,
)

__all__ = ["PredictionFigures", "prediction_crb_rms", "prediction_figures"]
