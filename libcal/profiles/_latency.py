"""The latency between the scanner's and the robot's clocks, from sweeps over the criterion sphere.

A wrong latency ``τ`` pairs each profile with the flange pose of a slightly different instant, so
the assembled sphere moves by ``−v·δτ`` along the sweep velocity ``v``: opposite for the forward
and the backward pass over the same sphere. The estimate is the ``τ`` at which the two passes'
sphere centres coincide — Gauss–Newton on the centre gaps ``d_j(τ) = c_fwd,j(τ) − c_bwd,j(τ)``
of every sweep ``j`` (3 equations each, 1 unknown), the sensitivity ``∂d/∂τ`` by central
differences, each centre a fixed-radius geometric fit on the points a robust fit kept at the
starting value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from libcal._validation import FloatArray, as_transform
from libcal.fitting import fit_sphere
from libcal.fitting._geometric import covariance, solve_lm
from libcal.profiles._profiles import ProfileSet, assemble_profiles, split_passes
from libcal.profiles._se3 import check_stream


@dataclass(frozen=True, eq=False)
class Sweep:
    """One sweep forward and back over the sphere, and the robot's pose stream during it.

    Attributes
    ----------
    profiles : every profile of the sweep (scanner clock); split into passes by
        :func:`split_passes`.
    robot_times : (N,) s, the pose stream's times (robot clock).
    T_B_E : (N, 4, 4) the stream's flange poses in {B}, mm.
    T_B_E_ref : (4, 4) the reference flange pose both passes are assembled at.
    """

    profiles: ProfileSet
    robot_times: FloatArray
    T_B_E: FloatArray
    T_B_E_ref: FloatArray

    def __post_init__(self) -> None:
        t, P = check_stream(self.robot_times, self.T_B_E, "T_B_E")
        object.__setattr__(self, "robot_times", t)
        object.__setattr__(self, "T_B_E", P)
        object.__setattr__(self, "T_B_E_ref", as_transform(self.T_B_E_ref, "T_B_E_ref"))


@dataclass(frozen=True, eq=False)
class LatencyEstimate:
    """The estimated latency and its quality figures.

    Attributes
    ----------
    latency : s, ``τ = t_robot − t_scanner``.
    std : s, 1σ of ``latency`` from the centre fits' covariances.
    gap_rms : mm, RMS over sweeps of ``|c_fwd − c_bwd|`` at ``latency`` (what ``τ`` cannot explain:
        noise, path errors, a wrong ``T_S_B`` rotation).
    gap_initial_rms : mm, the same at the starting value.
    sensitivity : mm/s, ``‖∂d/∂τ‖`` RMS over sweeps: twice the sweep speed across the plane.
    centres_forward, centres_backward : (J, 3) mm in {S}, the passes' centres at ``latency``.
    n_sweeps : J.
    iterations : Gauss–Newton steps taken.
    converged : the last step was below ``tolerance``.
    message : how it ended.
    """

    latency: float
    std: float
    gap_rms: float
    gap_initial_rms: float
    sensitivity: float
    centres_forward: FloatArray
    centres_backward: FloatArray
    n_sweeps: int
    iterations: int
    converged: bool
    message: str


@dataclass(frozen=True)
class _Pass:
    """One pass, the indices of its points the robust fit kept, and its starting centre."""

    profiles: ProfileSet
    keep: np.ndarray
    centre: FloatArray


def _passes(
    sweep: Sweep, T_S_B: FloatArray, tau0: float, radius: float, rng: np.random.Generator
) -> list[_Pass]:
    forward, backward = split_passes(sweep.profiles, sweep.robot_times, sweep.T_B_E, T_S_B, tau0)
    out = []
    for name, prof in (("forward", forward), ("backward", backward)):
        if len(prof.points) < 50:
            raise ValueError(
                f"sweeps: the {name} pass has {len(prof.points)} points (at least 50 needed): "
                "the sweep must cross the sphere both ways"
            )
        cloud = assemble_profiles(prof, sweep.robot_times, sweep.T_B_E, T_S_B, sweep.T_B_E_ref, tau0)
        fit = fit_sphere(cloud, rng, radius=radius)
        out.append(_Pass(prof, np.asarray(fit.inliers), np.asarray(fit.centre)))
    return out


def _centre(
    sweep: Sweep, p: _Pass, T_S_B: FloatArray, tau: float, radius: float
) -> tuple[FloatArray, FloatArray]:
    cloud = assemble_profiles(p.profiles, sweep.robot_times, sweep.T_B_E, T_S_B, sweep.T_B_E_ref, tau)
    sol = solve_lm(cloud[p.keep], p.centre, radius, fix_radius=True)
    cov, _, _ = covariance(sol, True)
    return np.asarray(sol.centre), cov


def estimate_latency(
    sweeps: Sequence[Sweep],
    T_S_B: Any,
    rng: np.random.Generator,
    *,
    initial: float = 0.0,
    radius: float = 30.0,
    step: float = 1e-3,
    tolerance: float = 1e-6,
    max_iterations: int = 10,
) -> LatencyEstimate:
    """Estimate the scanner-to-robot latency from sweeps forward and back over the sphere.

    Parameters
    ----------
    sweeps : J ≥ 1 sweeps, each crossing the sphere forward and back through the laser plane.
    T_S_B : (4, 4) the robot base in {S} (a prior: its rotation carries the motion into {S}).
    rng : draws the robust fits' RANSAC samples (the only randomness).
    initial : s, the starting latency; the passes are told apart with it, so it need only be
        right to a fraction of a pass (tens of ms).
    radius : mm, the criterion sphere's radius.
    step : s, the central-difference step of ``∂d/∂τ``.
    tolerance : s; converged when a Gauss–Newton step is smaller.
    max_iterations : Gauss–Newton step limit.

    Returns
    -------
    LatencyEstimate
        The latency, its σ, the centre gaps before and after, and the passes' centres.

    Raises
    ------
    ValueError
        No sweeps, a pass with too few points, a sweep whose stream does not cover its profiles at
        the trial latencies, or a sweep with no speed across the plane (zero sensitivity).
    """
    if len(sweeps) == 0:
        raise ValueError("sweeps: at least one sweep forward and back is needed")
    S_B = as_transform(T_S_B, "T_S_B")
    if not (step > 0 and tolerance > 0 and max_iterations >= 1):
        raise ValueError("step, tolerance, max_iterations: must be positive")
    passes = [_passes(s, S_B, initial, radius, rng) for s in sweeps]

    def gaps(tau: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        fwd = [_centre(s, p[0], S_B, tau, radius) for s, p in zip(sweeps, passes, strict=True)]
        bwd = [_centre(s, p[1], S_B, tau, radius) for s, p in zip(sweeps, passes, strict=True)]
        cf = np.array([c for c, _ in fwd])
        cb = np.array([c for c, _ in bwd])
        cov = np.array([a + b for (_, a), (_, b) in zip(fwd, bwd, strict=True)])
        return cf - cb, cov, cf, cb

    tau = float(initial)
    d, cov, cf, cb = gaps(tau)
    gap_initial = float(np.sqrt(np.mean(np.sum(d**2, axis=1))))
    converged, message, iterations = False, "iteration limit", 0
    J = np.zeros_like(d)
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (the count is reported)
        J = (gaps(tau + step)[0] - gaps(tau - step)[0]) / (2.0 * step)
        jj = float(np.sum(J * J))
        if jj <= 0 or not np.isfinite(jj):
            raise ValueError(
                "sweeps: the centre gap does not change with the latency (no motion across the plane)"
            )
        delta = -float(np.sum(J * d)) / jj
        tau += delta
        d, cov, cf, cb = gaps(tau)
        if abs(delta) < tolerance:
            converged, message = True, f"step {abs(delta):.2e} s below tolerance"
            break
    jj = float(np.sum(J * J))
    var = float(np.einsum("ji,jik,jk->", J, cov, J)) / jj**2
    return LatencyEstimate(
        latency=tau,
        std=float(np.sqrt(var)),
        gap_rms=float(np.sqrt(np.mean(np.sum(d**2, axis=1)))),
        gap_initial_rms=gap_initial,
        sensitivity=float(np.sqrt(jj / len(sweeps))),
        centres_forward=cf,
        centres_backward=cb,
        n_sweeps=len(sweeps),
        iterations=iterations,
        converged=converged,
        message=message,
    )
