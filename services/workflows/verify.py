"""Verifying a calibration: k-fold cross-validation, a held-out set, and the go/no-go verdict."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from libcal import CellModel
from libcal.identification import CalibrationResult, Observations
from libcal.verification import (
    AcceptanceThresholds,
    AcceptanceVerdict,
    CrossValidation,
    PaperMetrics,
    PredictionFigures,
    cross_validate,
    evaluate_acceptance,
    prediction_figures,
)
from schemas.calibration import CalibrationMethod
from services.io import CalibrationData, default_ids
from services.workflows._checks import require_same_robot
from services.workflows.calibrate import METHODS, calibrate


@dataclass(frozen=True)
class Verification:
    """What :func:`verify` found.

    Attributes
    ----------
    crossval : k-fold figures of the result's method on the fitting dataset (mm, measured centres).
    holdout : the result's figures on a separate dataset (mm, measured centres), or None.
    verdict : the go/no-go decision; its held-out checks use ``holdout`` when given, else the
        pooled k-fold figures.
    seed : seed of the fold shuffle.
    """

    crossval: CrossValidation
    holdout: PredictionFigures | None
    verdict: AcceptanceVerdict
    seed: int


def _refit(
    result: CalibrationResult, data: CalibrationData
) -> Callable[[Observations, CellModel], CalibrationResult]:
    """The calibration that made ``result``, as ``f(obs, prior)`` for cross-validation.

    ``identified`` refits with the parameters ``result`` held at the prior held there too, so
    every fold estimates the same model.
    """
    if result.method not in METHODS:
        raise ValueError(f"method: unknown {result.method!r}; choose one of {list(METHODS)}")
    method = cast(CalibrationMethod, result.method)
    fix = [f.name for f in result.fixed] if method == "identified" else []

    def refit(obs: Observations, prior: CellModel) -> CalibrationResult:
        fold = CalibrationData(data.robot, obs, default_ids("f", obs.n), data.sphere_diameter, prior=prior)
        return calibrate(fold, method, fix=fix)

    return refit


def verify(
    result: CalibrationResult,
    data: CalibrationData,
    thresholds: AcceptanceThresholds,
    *,
    k: int = 5,
    seed: int = 0,
    holdout: CalibrationData | None = None,
    paper: PaperMetrics | None = None,
) -> Verification:
    """Cross-validate ``result``'s method on ``data`` (the dataset it was fitted to) and judge it.

    Each fold refits from ``result.prior`` with ``result``'s method; the folds come from
    ``default_rng(seed)``. ``holdout`` (poses not used in the fit) adds the calibrated model's own
    held-out figures. ``paper`` (the seed's Section IV-A figures of the result on raw scans) adds
    the checks of its e and e_std.

    Raises
    ------
    ValueError
        Bad ``k``, a dataset of another robot, or a fold the method cannot fit.
    """
    for name, d in (("dataset", data), ("holdout", holdout)):
        if d is not None:
            require_same_robot(result, d.observations.q, name)
    cv = cross_validate(
        data.observations, result.prior, np.random.default_rng(seed), k=k, method=_refit(result, data)
    )
    held = None
    if holdout is not None:
        held = prediction_figures(result.model, holdout.observations.q, holdout.observations.centres_S)
    verdict = evaluate_acceptance(
        result,
        thresholds,
        holdout=held or cv.pooled,
        paper_e=None if paper is None else paper.e,
        paper_std=None if paper is None else paper.e_std,
    )
    return Verification(cv, held, verdict, seed)
