"""End-to-end calibration from raw scans (issue 3), with the seed paper's Section IV-A figures.

Run: ``python bench/scans.py [--seeds 3] [--pitch-scale 2]``. Simulated area scans (Cognex
DS1000-like noise, dropouts, stem and chuck clutter, stray points) of the criterion sphere at 80
physically possible poses of the seed's cell, the robot scattering with its 0.11 mm repeatability.
Printed: held-out centre RMS of both approaches beside the centre-level solver given the exact
(scattered) centres, and the paper's metrics before and after beside the paper's own numbers.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from libcal import MeasurementVolume
from libcal.identification import (
    Observations,
    calibrate_from_scans,
    calibrate_identified,
    linear_initial_model,
)
from libcal.noise import repeatability_sigma
from libcal.planning import physical_poses
from libcal.simulation import paper_cell, scan_area
from libcal.verification import PaperMetrics, paper_metrics, prediction_figures

REPEATABILITY = 0.11
PAPER = {"before": (0.1493, 0.0789), "after": (0.0466, 0.0254)}


def describe(label: str, m: PaperMetrics, paper: tuple[float, float] | None) -> str:
    ref = f"   paper: e {paper[0]:.4f}, e_std {paper[1]:.4f}" if paper else ""
    return (
        f"  {label:44s} d {m.diameter:8.4f}  e {m.e:.4f}  e_max+ {m.e_max_plus:+.4f}  "
        f"e_max- {m.e_max_minus:+.4f}  e_std {m.e_std:.4f}{ref}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--pitch-scale", type=float, default=2.0, help="≥ 1; coarser scans run faster")
    args = ap.parse_args()
    true, nominal = paper_cell()
    volume = MeasurementVolume()
    held = physical_poses(nominal, volume, 300, np.random.default_rng(77))
    truth = true.predict_centres(held)
    sq: dict[str, list[float]] = {"two-stage": [], "direct": [], "centres": []}
    times: dict[str, list[float]] = {"two-stage": [], "direct": []}
    for seed in range(args.seeds):
        rng = np.random.default_rng(seed)
        q = physical_poses(nominal, volume, 80, rng)
        T_S_E = true.T_S_E(q)
        jitter = rng.normal(0.0, repeatability_sigma(REPEATABILITY), (80, 3)) @ true.T_S_B[:3, :3].T
        centres = true.predict_centres(q) + jitter
        stems = T_S_E[:, :3, 3] - centres
        stems /= np.linalg.norm(stems, axis=1, keepdims=True)
        clouds = [
            scan_area(c, s, rng, pitch_scale=args.pitch_scale).points
            for c, s in zip(centres, stems, strict=True)
        ]
        for approach in ("two-stage", "direct"):
            t0 = time.perf_counter()
            sc = calibrate_from_scans(q, clouds, nominal, rng, approach=approach, repeatability=REPEATABILITY)
            times[approach].append(time.perf_counter() - t0)
            sq[approach].append(prediction_figures(sc.result.model, held, truth).rms ** 2)
            if approach == "two-stage":
                two_stage = sc
        ref = calibrate_identified(Observations(q, centres), nominal)
        sq["centres"].append(prediction_figures(ref.model, held, truth).rms ** 2)
        if seed == 0:
            n_points = int(np.mean([len(c) for c in clouds]))
            fits = two_stage.scans.fits
            sphere_pts = [c[f.inliers] for c, f in zip(clouds, fits, strict=True) if f is not None]
            fitted = np.array([f.centre for f in fits if f is not None])
            used = two_stage.accepted
            hand_eye = calibrate_identified(Observations(q[used], fitted), nominal, estimate=[])
            metrics = {
                "before: nominal DH, T_S_B by eq. (24)": paper_metrics(
                    linear_initial_model(nominal, Observations(q[used], fitted)), q[used], sphere_pts, fitted
                ),
                "before: nominal DH, T_S_B and c_E fitted": paper_metrics(
                    hand_eye.model, q[used], sphere_pts, fitted
                ),
                "after: identified (two-stage)": paper_metrics(
                    two_stage.result.model, q[used], sphere_pts, fitted
                ),
            }
            rejected = len(two_stage.scans.rejected)
    rms = {k: float(np.sqrt(np.mean(v))) for k, v in sq.items()}
    print(
        f"== Raw scans → calibration: 80 physical poses, ~{n_points} points a scan, "
        f"repeatability {REPEATABILITY} mm, {args.seeds} seeds =="
    )
    print(f"  centre-level solver on the exact scattered centres: held-out RMS {rms['centres']:.4f} mm")
    for approach in ("two-stage", "direct"):
        print(
            f"  {approach:10s}: held-out RMS {rms[approach]:.4f} mm = "
            f"{rms[approach] / rms['centres']:.3f} × centre-level (goal ≤ 1.2); "
            f"{np.median(times[approach]):.1f} s per calibration"
        )
    print(f"  scans rejected in seed 0: {rejected} of 80")
    print("\n== The paper's Section IV-A figures (seed 0, all points mapped into {E}), mm ==")
    for label, m in metrics.items():
        print(describe(label, m, PAPER["before" if label.startswith("before") else "after"]))
    print("  (our 'before' with the linear T_S_B is far worse than the paper's: in the small measurement")
    print("   volume eq. (24) absorbs the Table II DH errors into T_S_B; the fitted hand-eye row is the")
    print("   fair 'uncalibrated robot' baseline. e_std after calibration sits at the scanner noise plus")
    print("   the robot's scatter, which no calibration removes.)")


if __name__ == "__main__":
    main()
