"""Latency between a line profiler's and the robot's clocks, recovered from the sphere sweeps.

Run: ``python bench/latency.py [--seeds 3] [--pitch-scale 3]``. The seed paper's cell; the robot
sweeps the criterion sphere 40 mm either side of a reference pose through the laser plane and
back (2 s, ~107 mm/s across the plane), its pose stream at 250 Hz on the true clock; the profiler
(Cognex DS1000-like noise, 500 profiles/s) stamps its profiles ``τ`` behind. For τ = 0…40 ms:

* the latency estimated from the sweep itself (the forward and the backward pass must agree);
* the sphere centre of the whole sweep assembled with the estimate, its error to the truth beside
  the error of a static snapshot (an area scan of the sphere at rest at the reference pose, same
  noise and pitch), RMS over the trials;
* and of the same profiles assembled at the true latency (what the estimate costs);
* beside it, the shift the latency causes without the estimate (each pass assembled at τ = 0).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from libcal.fitting import fit_sphere
from libcal.frames import invert, make_transform, rot_x
from libcal.profiles import assemble_profiles, estimate_latency, split_passes
from libcal.simulation import paper_cell, scan_area, simulate_sweep

LATENCIES_MS = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
TOLERANCE_MS = 0.5
CENTRE_RATIO = 1.1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--pitch-scale", type=float, default=3.0)
    a = ap.parse_args()
    true, nominal = paper_cell()
    centre_S = np.array([5.0, 0.0, 250.0])
    R_S_E = rot_x(np.pi)
    T_B_E_ref = invert(true.T_S_B) @ make_transform(R_S_E, centre_S - R_S_E @ true.c_E)
    d_B = true.T_S_B[:3, :3].T @ np.array([0.0, 1.0, 0.0])
    stem = -R_S_E @ true.c_E / np.linalg.norm(true.c_E)
    rows, swept, exact, static, shifts = [], [], [], [], []
    t0 = time.perf_counter()
    for tau_ms in LATENCIES_MS:
        for seed in range(a.seeds):
            rng = np.random.default_rng(1000 * seed + int(tau_ms))
            sweep = simulate_sweep(true, T_B_E_ref, d_B, 1e-3 * tau_ms, rng, pitch_scale=a.pitch_scale)
            est = estimate_latency([sweep], nominal.T_S_B, rng)
            args = (sweep.robot_times, sweep.T_B_E, nominal.T_S_B, T_B_E_ref)
            cloud = assemble_profiles(sweep.profiles, *args, est.latency)
            swept.append(fit_sphere(cloud, rng).centre - centre_S)
            at_truth = assemble_profiles(sweep.profiles, *args, 1e-3 * tau_ms)
            exact.append(fit_sphere(at_truth, rng).centre - centre_S)
            snap = scan_area(centre_S, stem, rng, pitch_scale=a.pitch_scale)
            static.append(fit_sphere(snap.points, rng).centre - centre_S)
            fwd, _ = split_passes(sweep.profiles, sweep.robot_times, sweep.T_B_E, nominal.T_S_B)
            naive = assemble_profiles(fwd, *args, 0.0)
            shifts.append(float(np.linalg.norm(fit_sphere(naive, rng).centre - centre_S)))
            rows.append((tau_ms, seed, 1e3 * est.latency, 1e3 * (est.latency - 1e-3 * tau_ms), 1e3 * est.std))
    elapsed = time.perf_counter() - t0
    print(
        f"latency from sweeps: {len(rows)} trials, {a.seeds} seeds, "
        f"pitch scale {a.pitch_scale}, {elapsed:.0f} s"
    )
    print(f"  {'true ms':>8} {'max |error| ms':>15} {'σ ms':>8} {'shift without estimate mm':>26}")
    errors = np.array([r[3] for r in rows])
    for i, tau_ms in enumerate(LATENCIES_MS):
        sl = slice(i * a.seeds, (i + 1) * a.seeds)
        err = np.abs(errors[sl]).max()
        sigma = np.mean([r[4] for r in rows[sl]])
        print(f"  {tau_ms:8.1f} {err:15.4f} {sigma:8.4f} {np.mean(shifts[sl]):26.4f}")
    worst = float(np.abs(errors).max())
    ok = "ok" if worst <= TOLERANCE_MS else "FAILS"
    print(f"  worst latency error {worst:.4f} ms (bound {TOLERANCE_MS} ms): {ok}")
    rms_sweep, rms_exact, rms_static = (
        float(np.sqrt(np.mean(np.sum(np.square(c), axis=1)))) for c in (swept, exact, static)
    )
    ratio = rms_sweep / rms_static
    verdict = "ok" if ratio <= CENTRE_RATIO else "FAILS"
    print(
        f"  sphere centre RMS error: swept with the estimate {1e3 * rms_sweep:.2f} µm, "
        f"static snapshot {1e3 * rms_static:.2f} µm: {ratio:.3f}× (bound {CENTRE_RATIO}×): {verdict}"
    )
    print(
        f"  the same profiles at the true latency: {1e3 * rms_exact:.2f} µm "
        f"(the estimate costs {rms_sweep / rms_exact:.3f}×)"
    )
    print(
        f"  without the estimate at 40 ms each pass's centre moves {shifts[-1]:.3f} mm "
        f"({1e3 * np.mean(shifts[-a.seeds :]) / 40:.1f} µm per ms)"
    )


if __name__ == "__main__":
    main()
