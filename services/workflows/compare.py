"""The three calibration methods side by side on one simulated cell."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

from libcal.identification import Observations, halves_pairs
from libcal.verification import PredictionFigures, prediction_figures
from services.workflows.calibrate import METHODS, calibrate
from services.workflows.simulate import SimulatedRun


@dataclass(frozen=True)
class MethodFigures:
    """One method's outcome: its fit, and its held-out error against the true centres (mm)."""

    method: str
    identified: int
    parameters: int
    fit_rms: float
    heldout: PredictionFigures
    seconds: float


def compare_methods(
    run: SimulatedRun, progress: Callable[[str], None] = lambda _: None
) -> list[MethodFigures]:
    """Calibrate ``run.train`` with every method and evaluate each on ``run.holdout``'s poses.

    reference-6 differences the equal-posture pairs; the paper's method, which needs pairs of
    different orientation, differences :func:`~libcal.identification.halves_pairs` of the
    same observations. The reference is the true sphere centre (``run.true``) at each held-out
    pose, so the figures are the ambiguity-free accuracy of each method. ``run`` needs
    equal-posture pairs in its training set (``pose_set="paper-pairs"``) and a held-out set.
    """
    if run.holdout is None:
        raise ValueError("holdout: comparing methods needs held-out poses")
    q_h = run.holdout.observations.q
    truth = run.true.predict_centres(q_h)
    obs = run.train.observations
    pairs = halves_pairs(obs.n)
    across = replace(run.train, observations=Observations(obs.q, obs.centres_S, obs.centre_cov, pairs))
    rows = []
    for method in METHODS:
        progress(f"calibrating with {method}")
        start = time.perf_counter()
        result = calibrate(run.train if method == "reference-6" else across, method)
        seconds = time.perf_counter() - start
        rows.append(
            MethodFigures(
                method=result.method,
                identified=len(result.identified),
                parameters=len(result.parameter_names),
                fit_rms=result.rms,
                heldout=prediction_figures(result.model, q_h, truth),
                seconds=seconds,
            )
        )
    return rows
