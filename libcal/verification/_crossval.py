"""k-fold and hold-out evaluation of a calibration method on measured data."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from libcal.cell import CellModel
from libcal.identification import CalibrationResult, Observations, calibrate_identified
from libcal.verification._prediction import PredictionFigures

Method = Callable[[Observations, CellModel], CalibrationResult]


@dataclass(frozen=True)
class CrossValidation:
    """Held-out figures of a method: per fold, and pooled over every held-out pose.

    The errors are against *measured* centres, so they include the measurement noise: on a real
    cell, ``pooled.rms² ≈ prediction RMS² + 3σ²`` with σ the per-axis noise of a centre.
    """

    k: int
    folds: tuple[PredictionFigures, ...]
    pooled: PredictionFigures
    errors: np.ndarray  # (N,) mm, each pose's error when it was held out


def cross_validate(
    obs: Observations,
    prior: CellModel,
    rng: np.random.Generator,
    *,
    k: int = 5,
    method: Method = calibrate_identified,
) -> CrossValidation:
    """k-fold cross-validation: fit on k−1 folds, predict the measured centres of the k-th.

    Parameters
    ----------
    obs : all observations (N poses).
    prior : the model each fit starts from.
    rng : shuffles the observations into folds.
    k : number of folds (2 ≤ k ≤ N).
    method : the calibration method, ``f(obs, prior) -> CalibrationResult``.
    """
    if not 2 <= k <= obs.n:
        raise ValueError(f"k: need 2 ≤ k ≤ {obs.n} observations, got {k}")
    fold_of = rng.permutation(obs.n) % k
    errors = np.zeros(obs.n)
    folds = []
    for f in range(k):
        test = np.flatnonzero(fold_of == f)
        train = np.flatnonzero(fold_of != f)
        res = method(obs.subset(train), prior)
        e = np.linalg.norm(res.model.predict_centres(obs.q[test]) - obs.centres_S[test], axis=1)
        errors[test] = e
        folds.append(PredictionFigures.from_errors(e))
    return CrossValidation(k, tuple(folds), PredictionFigures.from_errors(errors), errors)


def holdout_split(n: int, fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random ``(train, test)`` index arrays with ``fraction`` of ``n`` observations held out."""
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction: must lie in (0, 1), got {fraction}")
    perm = rng.permutation(n)
    m = max(1, round(fraction * n))
    return np.sort(perm[m:]), np.sort(perm[:m])
