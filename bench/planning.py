"""Pose planning, verification and export benchmark (issue 4).

Run: ``python bench/planning.py [--seeds 20]``. One run prints: planned against random poses
(Monte Carlo at the solver issue's noise), the accuracy predicted before moving against the
Monte Carlo figure, planning time, the re-check's detection and false-alarm rates, target
correction on 10,000 targets, and the URDF export checked with a standard parser (yourdfpy).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import yourdfpy

from libcal import CellModel, MeasurementVolume, forward_kinematics
from libcal.export import cell_urdf, correct_targets
from libcal.frames import make_transform
from libcal.identification import Observations, calibrate_identified
from libcal.planning import physical_poses, plan_poses, seed_cell_obstacles, uniform_joint_poses
from libcal.simulation import measure_centres, paper_cell, repeatability_sigma
from libcal.verification import prediction_figures, recheck

CENTRE_SIGMA, REPEATABILITY = 0.015, 0.11
SIGMA = float(np.hypot(CENTRE_SIGMA, repeatability_sigma(REPEATABILITY)))


def holdout_rms(
    true: CellModel, nominal: CellModel, q: np.ndarray, held: np.ndarray, rng: np.random.Generator
) -> float:
    c = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
    res = calibrate_identified(Observations(q, c), nominal)
    return prediction_figures(res.model, held, true.predict_centres(held)).rms


def planned_vs_random(seeds: int) -> None:
    true, nominal = paper_cell()
    volume = MeasurementVolume()
    obstacles = seed_cell_obstacles(nominal)
    held = physical_poses(nominal, volume, 500, np.random.default_rng(99))
    counts = (30, 40, 50, 55, 60)
    plans = {}
    for n in counts:
        t0 = time.perf_counter()
        plans[n] = plan_poses(
            nominal, volume, n, np.random.default_rng(7), obstacles=obstacles, n_candidates=2000, sigma=SIGMA
        )
        if n == 40:
            t_plan = time.perf_counter() - t0
    sq: dict[str, list[float]] = {f"plan{n}": [] for n in counts}
    sq.update({"random40": [], "random80": []})
    for seed in range(seeds):
        rng = np.random.default_rng(500 + seed)
        for n in counts:
            sq[f"plan{n}"].append(holdout_rms(true, nominal, plans[n].q, held, rng) ** 2)
        for n in (40, 80):
            q = physical_poses(nominal, volume, n, rng)
            sq[f"random{n}"].append(holdout_rms(true, nominal, q, held, rng) ** 2)
    rms = {k: float(np.sqrt(np.mean(v))) for k, v in sq.items()}
    print(f"== Planned vs random physical poses, {seeds} seeds, noise σ {SIGMA:.4f} mm/axis ==")
    print(f"  planning time for 40 poses (2000 candidates, collision boxes): {t_plan:.1f} s (goal < 30 s)")
    print(f"  random 40: held-out RMS {rms['random40']:.4f} mm;  random 80: {rms['random80']:.4f} mm")
    for n in counts:
        p = plans[n]
        print(
            f"  planned {n}: held-out RMS {rms[f'plan{n}']:.4f} mm; predicted before moving "
            f"{p.predicted_rms:.4f} mm ({100 * (p.predicted_rms / rms[f'plan{n}'] - 1):+.1f} %, "
            f"goal ±20 %); {p.n_candidates} candidates, travel {p.travel:.1f} rad"
        )
    print(
        f"  planned 40 / random 40 = {rms['plan40'] / rms['random40']:.3f} (goal ≤ 0.85; "
        "published optimal-pose studies: 0.80–0.90)"
    )
    enough = [n for n in counts if rms[f"plan{n}"] <= rms["random80"]]
    print(f"  planned poses matching 80 random: {enough[0] if enough else '> 60'} (goal ≤ 50)\n")


def recheck_rates(trials: int) -> None:
    true, nominal = paper_cell()
    volume = MeasurementVolume()
    rng = np.random.default_rng(3)
    q = physical_poses(nominal, volume, 80, rng)
    c = measure_centres(true, q, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
    result = calibrate_identified(Observations(q, c), nominal)
    drifted = CellModel(
        true.robot, make_transform(np.eye(3), np.array([0.1, 0.0, 0.0])) @ true.T_S_B, true.c_E
    )
    pool = physical_poses(nominal, volume, 8 * trials, rng)
    print(f"== Re-check with 8 poses, α = 0.01, {trials} trials per case ==")
    for label, sigma in (("σ from the calibration's residuals", None), (f"σ given ({SIGMA:.4f})", SIGMA)):
        alarms = detections = 0
        for t in range(trials):
            qq = pool[8 * t : 8 * t + 8]
            for cell, unchanged in ((true, True), (drifted, False)):
                cc = measure_centres(cell, qq, rng, centre_sigma=CENTRE_SIGMA, repeatability=REPEATABILITY)
                flagged = recheck(result, qq, cc, sigma=sigma).drift_detected
                alarms += flagged and unchanged
                detections += flagged and not unchanged
        print(
            f"  {label}: 0.1 mm scanner drift detected {100 * detections / trials:.1f} %, "
            f"false alarms on the unchanged cell {100 * alarms / trials:.1f} % (design: 1 %)"
        )
    print()


def target_correction() -> None:
    true, nominal = paper_cell()
    q = uniform_joint_poses(nominal.robot, 10_000, np.random.default_rng(4))
    desired = forward_kinematics(nominal.robot, q)
    raw = np.linalg.norm(forward_kinematics(true.robot, q)[:, :3, 3] - desired[:, :3, 3], axis=1)
    print("== Target correction, 10,000 random targets over the joint ranges (true = Table II errors) ==")
    for allow in (False, True):
        t0 = time.perf_counter()
        out = correct_targets(true.robot, nominal.robot, desired, q_near=q, allow_configuration_change=allow)
        elapsed = time.perf_counter() - t0
        reached = forward_kinematics(true.robot, out.q)
        err = np.linalg.norm(reached[:, :3, 3] - desired[:, :3, 3], axis=1)[out.reachable]
        outcomes = ("kept", "changed", "refused", "unreachable")
        kinds = {k: 100 * out.configuration.count(k) / len(q) for k in outcomes}
        print(
            f"  {'configuration change allowed' if allow else 'taught configuration kept'}: "
            f"reachable {100 * out.reachable.mean():.2f} % ("
            + ", ".join(f"{k} {v:.2f} %" for k, v in kinds.items())
            + f"), of those < 0.01 mm {100 * np.mean(err < 0.01):.2f} % (goal ≥ 99 %), "
            f"99th percentile {np.percentile(err, 99):.2e} mm, {elapsed:.2f} s"
        )
    print(f"  uncorrected: median {np.median(raw):.3f} mm, 99th percentile {np.percentile(raw, 99):.3f} mm\n")


def urdf_check() -> None:
    true, _ = paper_cell()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cell.urdf"
        path.write_text(cell_urdf(true))
        urdf = yourdfpy.URDF.load(str(path), load_meshes=False)
        worst = 0.0
        for q in uniform_joint_poses(true.robot, 200, np.random.default_rng(5)):
            urdf.update_cfg(q)
            T = urdf.get_transform("link_6", "scanner").copy()
            T[:3, 3] *= 1000.0
            worst = max(worst, float(np.abs(T - true.T_S_B @ forward_kinematics(true.robot, q)[0]).max()))
    print(
        f"== URDF (yourdfpy {yourdfpy.__version__}): largest FK difference over 200 poses "
        f"{worst:.2e} (mm / rotation entries; goal ≤ 1e-9) =="
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--recheck-trials", type=int, default=500)
    args = parser.parse_args()
    planned_vs_random(args.seeds)
    recheck_rates(args.recheck_trials)
    target_correction()
    urdf_check()


if __name__ == "__main__":
    main()
