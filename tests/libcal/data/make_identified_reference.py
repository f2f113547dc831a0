"""Write ``identified_reference.json``: calibrate_identified's output on three fixed cases.

Run once with the implementation to be preserved (``python tests/libcal/data/make_identified_reference.py``);
``tests/libcal/test_identified_reference.py`` then asserts that later implementations give the same
results to 1e-9 (issue 16: the solver made faster without changing its results). The file was
written by the implementation of libcal.identification as of commit ec3f364 (before the issue-16
speed-up of the solver), run at commit cdf4a9a; regenerated deliberately on branch ``vce`` (issue
16 item 5) when the variance components became the converged REML estimate instead of the 50-round
cap of the rescaling iteration (the two weighted cases' noise and results changed; the other two
to 1e-11).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from libcal import MeasurementVolume
from libcal.identification import CalibrationResult, Observations, calibrate_identified
from libcal.planning import physical_poses
from libcal.simulation import add_gross_errors, measure_centres, paper_cell

OUT = Path(__file__).with_name("identified_reference.json")


def cases() -> dict[str, tuple[Observations, dict[str, object]]]:
    """The fixed cases: name → (observations, keyword arguments of calibrate_identified)."""
    true, nominal = paper_cell()
    rng = np.random.default_rng(1616)
    q = physical_poses(nominal, MeasurementVolume(), 80, rng)
    clean = measure_centres(true, q, rng, centre_sigma=0.015, repeatability=0.11)
    gross, _ = add_gross_errors(clean, 0.05, rng)
    cov = np.broadcast_to((0.015**2 + (0.11 / 3.615) ** 2) * np.eye(3), (80, 3, 3)).copy()
    return {
        "gross errors, defaults": (Observations(q, gross), {}),
        "clean, defaults": (Observations(q, clean), {}),
        "gross errors, centre covariance given": (Observations(q, gross, centre_cov=cov), {}),
        "clean, unweighted, no outlier test": (
            Observations(q, clean),
            {"weighting": "none", "outlier_rejection": False},
        ),
    }


def summary(result: CalibrationResult) -> dict[str, object]:
    """The figures a calibration reports, as JSON."""
    return {
        "identified": list(result.identified),
        "delta": result.delta.tolist(),
        "std": result.std.tolist(),
        "residuals": result.residuals.tolist(),
        "rms": result.rms,
        "outliers": [o.index for o in result.outliers],
        "noise": None if result.noise is None else [result.noise.scanner_sigma, result.noise.joint_sigma],
    }


def main() -> None:
    _, nominal = paper_cell()
    out = {name: summary(calibrate_identified(obs, nominal, **kw)) for name, (obs, kw) in cases().items()}  # type: ignore[arg-type]
    OUT.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
