"""Solver benchmark (issue 2): Table III, noise against the Cramér–Rao bound, identifiability, speed.

Run: ``python bench/solver.py [--seeds 30] [--quick | --timing]``; issue 13 adds gross outliers, held groups,
Hayati tilts (β, beside the modified-DH-only fit) and per-pose weighting, each beside its bound and
(outliers) the inlier-only refit. Every figure
is printed beside the seed paper's own number, or beside the peer's
(scipy.optimize.least_squares with finite differences) from this run.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from libcal import CellModel, MeasurementVolume
from libcal.cell import POSE_PARAMETER_NAMES, SPHERE_PARAMETER_NAMES
from libcal.identification import (
    CalibrationResult,
    CentreNoise,
    Observations,
    calibrate_identified,
    calibrate_paper,
    calibrate_reference6,
    linear_initial_model,
)
from libcal.kinematics import sphere_centre_jacobian
from libcal.planning import physical_poses, uniform_joint_poses
from libcal.simulation import (
    add_gross_errors,
    equal_posture_pairs,
    measure_centres,
    paper_cell,
    physical_equal_posture_pairs,
    repeatability_sigma,
    ur10_cell,
)
from libcal.verification import prediction_crb_rms, prediction_figures

PAPER_TABLE_III = {
    "reference-6": (-35.1013, 17.2442, 360.0160),
    "paper": (-34.9568, 16.9489, 360.0065),
}
CENTRE_SIGMA = 0.015
REPEATABILITY = 0.11


def pairs_of(n_pairs: int) -> np.ndarray:
    return np.arange(2 * n_pairs).reshape(n_pairs, 2)


def table_iii(rng: np.random.Generator) -> None:
    true, nominal = paper_cell()
    q6 = equal_posture_pairs(nominal.robot, 100, rng).reshape(-1, 6)
    q = uniform_joint_poses(nominal.robot, 200, rng)
    held = uniform_joint_poses(nominal.robot, 1000, rng)
    truth = true.predict_centres(held)
    runs = {
        "reference-6": calibrate_reference6(
            Observations(q6, true.predict_centres(q6), pairs=pairs_of(100)), nominal
        ),
        "paper": calibrate_paper(Observations(q, true.predict_centres(q), pairs=pairs_of(100)), nominal),
        "identified": calibrate_identified(Observations(q, true.predict_centres(q)), nominal),
    }
    print("== Table III: paper's set-up, 100 pairs, ideal data; held-out on 1000 uniform poses ==")
    print(f"{'method':12s} {'mean mm':>11s} {'max mm':>11s}   c_E recovered (mm)            paper's c_E")
    for name, res in runs.items():
        pf = prediction_figures(res.model, held, truth)
        c = res.model.c_E
        ref = PAPER_TABLE_III.get(name)
        ref_s = "({:.4f}, {:.4f}, {:.4f})".format(*ref) if ref else "—"
        print(f"{name:12s} {pf.mean:11.3e} {pf.max:11.3e}   ({c[0]:.4f}, {c[1]:.4f}, {c[2]:.4f})  {ref_s}")
    print("  true c_E = (-35, 17, 360). paper: one step, BRIEF anchor 0.017 mean / 0.04 max mm;")
    print("  identified fixes d6, θ6 at nominal, so its c_E absorbs their true errors (Δd6 = 0.2042 mm,")
    print("  Δθ6 = 0.0102 rad) — a different but equivalent parametrisation, not an error.")
    print("  reference-6 gets [6]'s equal-posture pairs; with equal postures the scanner position")
    print("  cancels from eq. (23), so paper and identified get 100 pairs of independent poses.\n")


def noise_monte_carlo(seeds: int) -> None:
    true, nominal = paper_cell()
    volume = MeasurementVolume()
    sigma = float(np.hypot(CENTRE_SIGMA, repeatability_sigma(REPEATABILITY)))
    sq: dict[str, list[float]] = {"reference-6": [], "paper": [], "identified": [], "crb": []}
    for seed in range(seeds):
        rng = np.random.default_rng(1000 + seed)
        q = physical_poses(nominal, volume, 80, rng)
        q6 = physical_equal_posture_pairs(nominal, volume, 40, rng).reshape(-1, 6)
        held = physical_poses(nominal, volume, 300, rng)
        truth = true.predict_centres(held)

        c, c6 = (
            measure_centres(true, qq, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
            for qq in (q, q6)
        )
        results = [
            calibrate_reference6(Observations(q6, c6, pairs=pairs_of(40)), nominal),
            calibrate_paper(Observations(q, c), nominal),
            calibrate_identified(Observations(q, c), nominal),
        ]
        for res in results:
            sq[res.method].append(prediction_figures(res.model, held, truth).rms ** 2)
        sq["crb"].append(prediction_crb_rms(true, q, sigma, held) ** 2)
    crb = float(np.sqrt(np.mean(sq["crb"])))
    print(
        f"== With noise: centre σ {CENTRE_SIGMA} mm/axis, repeatability RP {REPEATABILITY} mm "
        f"(σ {repeatability_sigma(REPEATABILITY):.4f} mm/axis), 80 physical poses, {seeds} seeds =="
    )
    print(f"  Cramér–Rao bound on held-out RMS: {crb:.4f} mm   (BRIEF anchor: ~0.016 mm)")
    anchors = {"reference-6": "—", "paper": "0.035", "identified": "0.020 (goal ≤ 1.05× bound)"}
    for name in ("reference-6", "paper", "identified"):
        rms = float(np.sqrt(np.mean(sq[name])))
        print(f"  {name:12s} held-out RMS {rms:.4f} mm = {rms / crb:6.3f} × bound   BRIEF: {anchors[name]}")
    print()


def identifiability() -> None:
    print("== Identifiable parameters (physical poses, 80) ==")
    for label, (true, nominal) in (
        ("ABB IRB6650S", paper_cell()),
        ("UR10", ur10_cell(np.random.default_rng(7))),
    ):
        rng = np.random.default_rng(3)
        q = physical_poses(nominal, MeasurementVolume(), 80, rng)
        res = calibrate_identified(Observations(q, true.predict_centres(q)), nominal)
        print(
            f"  {label}: {len(res.identified)} of {len(res.parameter_names)} identified "
            f"(condition number {res.condition_number:.3g}); fixed:"
        )
        for f in res.fixed:
            print(f"    {f.name:8s} {f.reason}")
    print("  BRIEF anchor for the IRB6650S: 26 of 33 in modified DH alone; the tilt β2 makes it 27 of 34\n")


def peer_solve(nominal: CellModel, obs: Observations, ours: CalibrationResult) -> tuple[float, float, int]:
    """scipy least_squares (LM, 2-point FD) on our problem: same start, same free parameters."""
    cols = [ours.parameter_names.index(nm) for nm in ours.identified]
    start = linear_initial_model(nominal, obs)

    def residuals(x: np.ndarray) -> np.ndarray:
        step = np.zeros(len(ours.parameter_names))
        step[cols] = x
        return (obs.centres_S - start.updated(step).predict_centres(obs.q)).ravel()

    t0 = time.perf_counter()
    peer = least_squares(residuals, np.zeros(len(cols)), jac="2-point", method="lm", x_scale="jac")
    elapsed = time.perf_counter() - t0
    rms = float(np.sqrt(np.mean(np.sum(residuals(peer.x).reshape(-1, 3) ** 2, axis=1))))
    return elapsed, rms, int(peer.nfev)


def timing() -> None:
    true, nominal = paper_cell()
    print("== Solve time (physical poses, noisy) — ours vs scipy least_squares, 2-point FD ==")
    for n in (80, 1000):
        rng = np.random.default_rng(11)
        q = physical_poses(nominal, MeasurementVolume(), n, rng)
        c = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
        obs = Observations(q, c)
        reps = 20 if n <= 100 else 5
        t0 = time.perf_counter()
        for _ in range(reps):
            ours = calibrate_identified(obs, nominal)
        t_ours = (time.perf_counter() - t0) / reps
        t_peer, peer_rms, nfev = peer_solve(nominal, obs, ours)
        goal = "< 20 ms" if n <= 100 else "< 200 ms"
        print(
            f"  {n:5d} poses: ours {1e3 * t_ours:8.2f} ms (goal {goal}, residual RMS {ours.rms:.5f})"
            f"   scipy FD {1e3 * t_peer:8.2f} ms (residual RMS {peer_rms:.5f}, {nfev} evals)"
        )
    print()


def _pool(nominal: CellModel, n: int, seed: int) -> np.ndarray:
    """A pool of physical poses to draw fitting sets from (generating poses is the slow part)."""
    return physical_poses(nominal, MeasurementVolume(), n, np.random.default_rng(seed))


def _rms(sq: list[float]) -> float:
    return float(np.sqrt(np.mean(sq)))


def outliers(seeds: int) -> None:
    true, nominal = paper_cell()
    pool = _pool(nominal, 700, 71)
    held = pool[500:]
    truth = true.predict_centres(held)
    sigma = float(np.hypot(CENTRE_SIGMA, repeatability_sigma(REPEATABILITY)))
    print(f"== Gross outliers (2–5 mm), 80 physical poses, IRB6650S, {seeds} seeds ==")
    print(
        f"  {'case':10s} {'ours mm':>9s} {'inlier refit':>12s} {'ratio':>6s} {'bound':>7s} "
        f"{'huber':>7s} {'no test':>8s}  recall  false rej."
    )
    for fraction in (0.0, 0.03, 0.10):
        sq: dict[str, list[float]] = {"ours": [], "ref": [], "crb": [], "huber": [], "plain": []}
        found = n_bad = false = n_good = unchanged = 0
        for seed in range(seeds):
            rng = np.random.default_rng(5000 + seed)
            q = pool[rng.choice(500, 80, replace=False)]
            c0 = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
            c, bad = add_gross_errors(c0, fraction, rng)
            ours = calibrate_identified(Observations(q, c), nominal)
            good = np.setdiff1d(np.arange(80), bad)
            ref = calibrate_identified(Observations(q[good], c[good]), nominal, outlier_rejection=False)
            plain = calibrate_identified(Observations(q, c), nominal, outlier_rejection=False)
            huber = calibrate_identified(Observations(q, c), nominal, outlier_rejection=False, robust="huber")
            flagged = {o.index for o in ours.outliers}
            found += len(flagged & set(bad.tolist()))
            false += len(flagged - set(bad.tolist()))
            n_bad, n_good = n_bad + len(bad), n_good + len(good)
            unchanged += int(fraction == 0 and not flagged and np.array_equal(ours.delta, plain.delta))
            for key, res in (("ours", ours), ("ref", ref), ("huber", huber), ("plain", plain)):
                sq[key].append(prediction_figures(res.model, held, truth).rms ** 2)
            sq["crb"].append(prediction_crb_rms(true, q[good], sigma, held) ** 2)
        r = {k: _rms(v) for k, v in sq.items()}
        recall = f"{100 * found / n_bad:6.1f} %" if n_bad else "     —"
        print(
            f"  {100 * fraction:4.0f} %     {r['ours']:9.4f} {r['ref']:12.4f} {r['ours'] / r['ref']:6.3f} "
            f"{r['crb']:7.4f} {r['huber']:7.4f} {r['plain']:8.4f}  {recall}  {100 * false / n_good:5.2f} %"
            + (f"   (clean: {unchanged}/{seeds} results identical to the test off)" if fraction == 0 else "")
        )
    print("  goals: ratio ≤ 1.10 to the inlier-only refit; recall ≥ 99 %, false rejections ≤ 1 %;")
    print("  clean data: no rejections in ≥ 99 % of poses and results unchanged. The bound is on the")
    print("  inliers (the fitted poses without the blunders).\n")


def held_groups(seeds: int) -> None:
    true, nominal = paper_cell()
    pool = _pool(nominal, 700, 72)
    held = pool[500:]
    truth = true.predict_centres(held)
    sigma = float(np.hypot(CENTRE_SIGMA, repeatability_sigma(REPEATABILITY)))
    base, sphere = list(POSE_PARAMETER_NAMES), list(SPHERE_PARAMETER_NAMES)
    print(f"== Known groups held (80 physical poses, IRB6650S, {seeds} seeds), each against its own bound ==")
    for label, fix in (("none", []), ("T_S_B", base), ("c_E", sphere), ("both", base + sphere)):
        prior = CellModel(
            nominal.robot,
            true.T_S_B if set(base) <= set(fix) else nominal.T_S_B,
            true.c_E if set(sphere) <= set(fix) else nominal.c_E,
        )
        est = [nm for nm in true.parameter_names() if nm not in fix]
        sq: list[float] = []
        crb: list[float] = []
        for seed in range(seeds):
            rng = np.random.default_rng(6000 + seed)
            q = pool[rng.choice(500, 80, replace=False)]
            c = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
            res = calibrate_identified(Observations(q, c), prior, fix=fix)
            sq.append(prediction_figures(res.model, held, truth).rms ** 2)
            crb.append(prediction_crb_rms(true, q, sigma, held, estimated=est) ** 2)
        fixed = ", ".join(f.name for f in res.fixed if "on request" not in f.reason)
        print(
            f"  held {label:6s} {len(res.identified):2d} identified  held-out {_rms(sq):.4f} mm = "
            f"{_rms(sq) / _rms(crb):5.3f} × its bound {_rms(crb):.4f}   still fixed: {fixed}"
        )
    print(
        "  goal: T_S_B held ≤ 1.05 × its own bound with 24 parameters of modified DH (issue 13), 25 with β2\n"
    )


def _tilted(cell: CellModel, row: int, degrees: float) -> CellModel:
    """``cell`` with its robot's axis ``row + 1`` tilted by ``degrees`` about y of frame ``row`` (β)."""
    beta = np.zeros(cell.robot.n_joints)
    beta[row] = np.deg2rad(degrees)
    return CellModel(cell.robot.with_tilts(beta), cell.T_S_B, cell.c_E)


def tilts(seeds: int) -> None:
    paper_true, paper_nominal = paper_cell()
    ur_true, ur_nominal = ur10_cell(np.random.default_rng(5))
    sigma = float(np.hypot(CENTRE_SIGMA, repeatability_sigma(REPEATABILITY)))
    print(f"== Hayati tilt β on parallel axes, 80 physical poses, {seeds} seeds (noisy), MDH-only beside ==")
    head = f"{'ideal β':>9s} {'ideal MDH':>10s} {'noisy β':>8s} {'ratio':>6s} {'MDH':>7s} {'bound':>7s}"
    print(f"  {'truth':34s} {head}")
    cases = (
        ("IRB6650S, axes 2-3 by 0.03° (β2)", paper_true, paper_nominal, 2, 0.03, 74),
        ("UR10, axes 3-4 by 0.04° (β3)", ur_true, ur_nominal, 3, 0.04, 75),
    )
    for label, base_true, nominal, row, degrees, pool_seed in cases:
        true = _tilted(base_true, row, degrees)
        pool = _pool(nominal, 700, pool_seed)
        held = pool[500:]
        truth = true.predict_centres(held)
        mdh_fix = [f"beta{r}" for r in nominal.robot.tilt_rows]
        q0 = pool[:80]
        ideal = Observations(q0, true.predict_centres(q0))
        ideal_beta = prediction_figures(calibrate_identified(ideal, nominal).model, held, truth).rms
        ideal_mdh = prediction_figures(
            calibrate_identified(ideal, nominal, fix=mdh_fix).model, held, truth
        ).rms
        sq: dict[str, list[float]] = {"beta": [], "mdh": [], "crb": []}
        for seed in range(seeds):
            rng = np.random.default_rng(8000 + seed)
            q = pool[rng.choice(500, 80, replace=False)]
            obs = Observations(
                q, measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
            )
            for key, fix in (("beta", []), ("mdh", mdh_fix)):
                res = calibrate_identified(obs, nominal, fix=fix)
                sq[key].append(prediction_figures(res.model, held, truth).rms ** 2)
            sq["crb"].append(prediction_crb_rms(true, q, sigma, held) ** 2)
        r = {k: _rms(v) for k, v in sq.items()}
        print(
            f"  {label:34s} {ideal_beta:9.1e} {ideal_mdh:10.1e} {r['beta']:8.4f} {r['beta'] / r['crb']:6.3f} "
            f"{r['mdh']:7.4f} {r['crb']:7.4f}"
        )
    print("  held-out RMS against the true centres, mm; bound: Cramér–Rao with the β columns (the truth's")
    print("  model). goals: ideal with β ≤ 1e-9 mm, noisy with β ≤ 1.05 × bound; MDH-only keeps the tilt's")
    print("  systematic error whatever the data (issue 13)\n")


def weighting(seeds: int) -> None:
    true, nominal = ur10_cell(np.random.default_rng(5))
    pool = _pool(nominal, 600, 73)
    held = pool[450:]
    truth = true.predict_centres(held)
    s_scan, s_joint = 0.01, 4e-5
    n = true.robot.n_joints
    sq: dict[str, list[float]] = {"vce": [], "known": [], "none": [], "crb": []}
    for seed in range(seeds):
        rng = np.random.default_rng(7000 + seed)
        q = pool[rng.choice(450, 80, replace=False)]
        obs = Observations(q, measure_centres(true, q, rng, centre_sigma=s_scan, joint_sigma=s_joint))
        runs = {
            "vce": calibrate_identified(obs, nominal),
            "known": calibrate_identified(obs, nominal, noise=CentreNoise(s_scan, s_joint)),
            "none": calibrate_identified(obs, nominal, weighting="none"),
        }
        for key, res in runs.items():
            sq[key].append(prediction_figures(res.model, held, truth).rms ** 2)
        J_q = sphere_centre_jacobian(true.robot, q, true.T_S_B, true.c_E)[1][:, :, 3 * n : 4 * n]
        cov = s_scan**2 * np.eye(3) + s_joint**2 * np.einsum("nij,nkj->nik", J_q, J_q)
        sq["crb"].append(prediction_crb_rms(true, q, 0.0, held, centre_cov=cov) ** 2)
    r = {k: _rms(v) for k, v in sq.items()}
    print(
        f"== Weighting: UR10, joint noise σ_q {1e6 * s_joint:.0f} µrad + scanner σ {s_scan} mm, 80 poses, "
        f"{seeds} seeds =="
    )
    print(f"  bound for the per-pose covariance: {r['crb']:.4f} mm")
    for key, label in (
        ("vce", "weighted, components by VCE"),
        ("known", "weighted, true components"),
        ("none", "unweighted"),
    ):
        print(f"  {label:30s} {r[key]:.4f} mm = {r[key] / r['crb']:5.3f} × bound")
    print("  goal: weighted ≤ 1.02 × bound (Monte Carlo scatter of the ratio ≈ ±2 % at 20 seeds)\n")


def timing_spread(repeats: int = 20, peer_repeats: int = 3) -> None:
    """Issue 16: median and worst of ``repeats`` solves at 80 and 1000 poses (wall and this
    process's CPU time), against scipy's FD solver in the same run (median of ``peer_repeats``),
    and the cause of the old spread shown: the same solves with BLAS left on its default threads
    (``libcal._threads``' limit switched off for that row)."""
    import contextlib
    import os
    import statistics

    from threadpoolctl import ThreadpoolController

    import libcal._threads as threads

    info = ThreadpoolController().info()
    default_threads = info[0]["num_threads"] if info else 1
    true, nominal = paper_cell()
    goals = {80: 5.0, 1000: 50.0}
    print(
        f"== Solve time, {repeats} repeats (issue 16: 80 ≤ 5 ms, 1000 ≤ 50 ms, ≥ 20× scipy FD); "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores =="
    )

    class _NoLimit:
        def limit(self, **_: object) -> contextlib.nullcontext[None]:
            return contextlib.nullcontext()

    def times(obs: Observations, **options: Any) -> tuple[list[float], list[float]]:
        calibrate_identified(obs, nominal, **options)
        wall, cpu = [], []
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            calibrate_identified(obs, nominal, **options)
            wall.append(1e3 * (time.perf_counter() - t0))
            cpu.append(1e3 * (time.process_time() - c0))
        return wall, cpu

    for n in (80, 1000):
        rng = np.random.default_rng(11)
        q = physical_poses(nominal, MeasurementVolume(), n, rng)
        c = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
        obs = Observations(q, c)
        ours, cpu = times(obs)
        original = threads._controller
        threads._controller = _NoLimit  # type: ignore[assignment]
        try:
            threaded, threaded_cpu = times(obs)
        finally:
            threads._controller = original
        result = calibrate_identified(obs, nominal)
        peers = [peer_solve(nominal, obs, result) for _ in range(peer_repeats)]
        t_peer = statistics.median(p[0] for p in peers)
        med, med_t = statistics.median(ours), statistics.median(threaded)
        print(
            f"  {n:5d} poses: wall median {med:7.2f} ms, worst {max(ours):7.2f} "
            f"(goal ≤ {goals[n]:g} ms: {'met' if med <= goals[n] else 'NOT met'}); "
            f"CPU median {statistics.median(cpu):7.2f} ms, worst {max(cpu):7.2f}"
        )
        print(
            f"  {'':5s}        scipy FD median of {peer_repeats} {1e3 * t_peer:8.1f} ms "
            f"({peers[0][2]} evals) = {1e3 * t_peer / med:5.1f}× ours (goal ≥ 20×: "
            f"{'met' if 1e3 * t_peer >= 20 * med else 'NOT met'})"
        )
        print(
            f"  {'':5s}        BLAS on {default_threads} threads: wall median {med_t:7.2f} ms, "
            f"worst {max(threaded):7.2f}; CPU median {statistics.median(threaded_cpu):7.2f} ms "
            "(the spinning threads' time counted)"
        )
        plain, _ = times(obs, outlier_rejection=False, weighting="none")
        print(
            f"  {'':5s}        the peer's problem (plain least squares: outlier test and weighting "
            f"off): wall median {statistics.median(plain):7.2f} ms, worst {max(plain):7.2f} = "
            f"{1e3 * t_peer / statistics.median(plain):5.1f}× faster than scipy FD"
        )
        print(f"  {'':5s}        where the time goes: {_breakdown(obs, nominal)}")
    print()


def _breakdown(obs: Observations, nominal: CellModel) -> str:
    """Kinematic evaluations of one solve (count × median cost) and the variance-component
    estimation's share, measured by wrapping the two functions for one run."""
    import statistics

    import libcal.identification._identified as identified
    import libcal.identification._sphere_centre as centre

    counted: list[float] = []
    vce: list[float] = []
    evaluate, estimate = centre.centre_residuals, identified.estimate_components

    def timed_evaluate(*a: object) -> object:
        t0 = time.perf_counter()
        out = evaluate(*a)  # type: ignore[arg-type]
        counted.append(time.perf_counter() - t0)
        return out

    def timed_estimate(*a: object, **k: object) -> object:
        t0 = time.perf_counter()
        out = estimate(*a, **k)  # type: ignore[arg-type]
        vce.append(time.perf_counter() - t0)
        return out

    centre.centre_residuals = timed_evaluate  # type: ignore[assignment]
    identified.estimate_components = timed_estimate  # type: ignore[assignment]
    try:
        t0 = time.perf_counter()
        calibrate_identified(obs, nominal)
        total = time.perf_counter() - t0
    finally:
        centre.centre_residuals, identified.estimate_components = evaluate, estimate
    per = statistics.median(counted)
    return (
        f"{len(counted)} kinematic evaluations × {1e3 * per:.2f} ms = {1e3 * len(counted) * per:.1f} ms, "
        f"VCE {1e3 * sum(vce):.1f} ms, the rest {1e3 * (total - sum(counted) - sum(vce)):.1f} ms "
        f"(of {1e3 * total:.1f} ms in this run)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=50, help="Monte Carlo seeds (≥ 20)")
    parser.add_argument("--quick", action="store_true", help="20 seeds and skip the timing section")
    parser.add_argument("--timing", action="store_true", help="only the solve-time sections")
    args = parser.parse_args()
    if args.timing:
        timing()
        timing_spread()
        return
    seeds = 20 if args.quick else args.seeds
    table_iii(np.random.default_rng(2024))
    noise_monte_carlo(seeds)
    identifiability()
    outliers(seeds)
    held_groups(seeds)
    tilts(seeds)
    weighting(seeds)
    if not args.quick:
        timing()
        timing_spread()


if __name__ == "__main__":
    main()
