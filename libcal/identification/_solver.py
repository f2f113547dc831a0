"""Levenberg–Marquardt on normal equations, with column scaling, over chosen parameter columns."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from libcal._threads import one_blas_thread
from libcal._validation import FloatArray
from libcal.cell import CellModel


@dataclass(frozen=True)
class NormalEquations:
    """``cost = Σ w·r²``, ``H = JᵀWJ`` and ``g = JᵀW r`` over the free columns, at one model.

    ``r`` is measured minus predicted, so the Gauss–Newton step is ``H⁻¹ g``.
    """

    cost: float
    H: FloatArray
    g: FloatArray


System = Callable[[CellModel], NormalEquations]

#: A cost decrease this small (relative) is rounding; with a step below STALL_STEP it is the end.
ROUND_OFF, STALL_STEP = 1e-13, 1e-7
#: Near the optimum the cost no longer resolves steps (its rounding floor), the gradient still
#: does: at the end, Gauss–Newton steps are taken without the cost test while the predicted
#: scaled step exceeds POLISH_STEP (at most POLISH_STEPS), so that where the iteration stops does
#: not depend on which trial steps rounding let through.
POLISH_STEP, POLISH_STEPS = 1e-9, 3


@dataclass(frozen=True)
class Solution:
    """Where Levenberg–Marquardt stopped."""

    model: CellModel
    equations: NormalEquations
    iterations: int
    converged: bool


@one_blas_thread
def levenberg_marquardt(
    model: CellModel,
    system: System,
    cols: np.ndarray,
    *,
    max_iterations: int,
    tolerance: float,
) -> Solution:
    """Minimise ``system``'s cost over the parameter columns ``cols`` from ``model``.

    The step is solved in columns scaled by ``sqrt(diag H)`` at the start (so mm and rad weigh
    alike) with Marquardt's diagonal damping; a step that raises the cost is retried with 10×
    the damping. Stops when the scaled step is below ``tolerance`` relative to the scaled
    parameters moved so far, or below :data:`STALL_STEP` while the cost falls by no more than
    rounding (:data:`ROUND_OFF`); then polishes (:data:`POLISH_STEP`).
    """
    n_par = len(model.parameter_names())
    eq = system(model)
    scale = np.sqrt(np.maximum(np.diag(eq.H), 1e-300))
    lam = 1e-6
    moved = np.zeros(len(cols))
    iterations = 0
    converged = False
    while iterations < max_iterations:
        iterations += 1
        Hs = eq.H / np.outer(scale, scale)
        gs = eq.g / scale
        while True:
            step_scaled = np.linalg.solve(Hs + lam * np.diag(np.diag(Hs)), gs)
            step = np.zeros(n_par)
            step[cols] = step_scaled / scale
            trial = model.updated(step)
            eq_t = system(trial)
            if eq_t.cost <= eq.cost * (1 + 1e-12) or lam > 1e8:
                break
            lam *= 10.0
        stalled = eq.cost - eq_t.cost <= ROUND_OFF * eq.cost
        model, eq = trial, eq_t
        moved += step_scaled
        lam = max(lam / 10.0, 1e-12)
        size = np.linalg.norm(step_scaled) / (1 + np.linalg.norm(moved))
        # Converged: the step is below the tolerance, or the cost no longer falls beyond round-off
        # while the step is small (whitened problems reach the floor of the normal equations' own
        # rounding before a 1e-10 step).
        if size < tolerance or (stalled and size < STALL_STEP):
            converged = True
            break
    for _ in range(POLISH_STEPS if converged else 0):
        try:
            step_scaled = np.linalg.solve(eq.H / np.outer(scale, scale), eq.g / scale)
        except np.linalg.LinAlgError:
            break
        if np.linalg.norm(step_scaled) / (1 + np.linalg.norm(moved)) < POLISH_STEP:
            break
        step = np.zeros(n_par)
        step[cols] = step_scaled / scale
        model = model.updated(step)
        eq = system(model)
        moved += step_scaled
        iterations += 1
    return Solution(model, eq, iterations, converged)


@one_blas_thread
def covariance_figures(H: FloatArray, s2: float) -> tuple[FloatArray, FloatArray, float]:
    """Standard deviations (k,), correlation (k, k) and condition number from ``H`` and ``σ̂²``.

    The covariance is ``σ̂² H⁻¹``; the condition number is that of the column-scaled Jacobian,
    ``sqrt(cond(D⁻¹ H D⁻¹))`` with ``D = sqrt(diag H)``.
    """
    d = np.sqrt(np.diag(H))
    Hs = H / np.outer(d, d)
    ev = np.linalg.eigvalsh(Hs)
    cov = s2 * np.linalg.inv(H)
    std = np.sqrt(np.diag(cov))
    return std, cov / np.outer(std, std), float(np.sqrt(ev[-1] / max(ev[0], 1e-300)))
