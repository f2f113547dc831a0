"""Simulated raw scans of a simulated run: one area scan of the criterion sphere per pose.

At each pose the true sphere centre, scattered by the robot's repeatability, is scanned by
libcal's laser-scanner model (DS1000-like noise, dropouts, stem and chuck clutter, stray points);
the stem points from the centre towards the flange. Bad scans can be injected for demos and tests.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from libcal import CellModel, FloatArray
from libcal.simulation import measure_centres, scan_area
from services.io import CalibrationData, CloudFormat, ScanData
from services.workflows.simulate import SimulatedRun

BadScanKind = Literal["empty", "planar", "nan", "wrong-size"]
#: What ``bad_scans`` injects, in turn: no points; the cloud flattened onto a plane; a few NaN
#: coordinates; the points of a sphere 20 % larger than the criterion sphere.
BAD_SCAN_KINDS: tuple[BadScanKind, ...] = get_args(BadScanKind)
#: Scale of the wrong-size sphere's points about its centre.
WRONG_SIZE = 1.2


@dataclass(frozen=True)
class ScanSettings:
    """How to scan a simulated run.

    Attributes
    ----------
    pitch_scale : ≥ 1, coarsens the scanner's pixel grid (1: ~10⁵ points a scan; 5: ~10⁴).
    cloud_format : file format of the clouds (also their suffix).
    bad_scans : training scans replaced by bad ones, kinds taken in turn from
        :data:`BAD_SCAN_KINDS`, at poses drawn at random.
    """

    pitch_scale: float = 2.0
    cloud_format: CloudFormat = "ply"
    bad_scans: int = 0

    def __post_init__(self) -> None:
        if not self.pitch_scale >= 1.0:
            raise ValueError(f"pitch_scale: expected >= 1, got {self.pitch_scale}")
        if self.bad_scans < 0:
            raise ValueError(f"bad_scans: must not be negative, got {self.bad_scans}")


@dataclass(frozen=True, eq=False)
class SimulatedScans:
    """The raw scans of a run: training scans, held-out scans (or None), the injected bad ones."""

    train: ScanData
    holdout: ScanData | None
    bad: Mapping[str, BadScanKind]


def _clouds(
    true: CellModel, q: FloatArray, repeatability: float, pitch_scale: float, rng: np.random.Generator
) -> tuple[list[FloatArray], FloatArray]:
    """One area scan ``(M_j, 3)`` mm in {S} per pose ``q`` ``(N, n)``; and the scattered true centres."""
    centres = measure_centres(true, q, rng, repeatability=repeatability)
    stems = true.T_S_E(q)[:, :3, 3] - centres
    stems /= np.linalg.norm(stems, axis=1, keepdims=True)
    clouds = [
        scan_area(c, s, rng, pitch_scale=pitch_scale).points for c, s in zip(centres, stems, strict=True)
    ]
    return clouds, centres


def bad_cloud(kind: BadScanKind, cloud: FloatArray, centre: FloatArray) -> FloatArray:
    """A bad version ``(M, 3)`` of a good scan ``cloud`` of the sphere centred at ``centre`` (3,)."""
    if kind == "empty":
        return np.empty((0, 3))
    bad = cloud.copy()
    if kind == "planar":
        bad[:, 2] = bad[:, 2].mean()
    elif kind == "nan":
        bad[:: max(1, len(bad) // 20), 2] = np.nan
    else:
        bad = centre + (cloud - centre) * WRONG_SIZE
    return bad


def _scan_data(
    data: CalibrationData, clouds: list[FloatArray], folder: str, settings: ScanSettings, extra: dict
) -> ScanData:
    return ScanData(
        robot=data.robot,
        q=data.observations.q,
        ids=data.ids,
        cloud_files=tuple(f"{folder}/{i}.{settings.cloud_format}" for i in data.ids),
        clouds=tuple(clouds),
        sphere_diameter=data.sphere_diameter,
        T_B_E=data.T_B_E,
        metadata={**data.metadata, "pitch_scale": settings.pitch_scale, **extra},
    )


def simulate_scans(
    run: SimulatedRun, settings: ScanSettings, folder: str, holdout_folder: str | None = None
) -> SimulatedScans:
    """Raw scans of ``run``'s training (and held-out) poses, clouds named ``<folder>/<id>.<format>``.

    Everything random comes from ``default_rng((seed, 1))`` of the run's seed. The centre-level
    measurements of ``run`` are not used: the scans are of the true centres, scattered anew.

    Raises
    ------
    ValueError
        More bad scans than training poses.
    """
    train = run.train
    n = len(train.ids)
    if settings.bad_scans > n:
        raise ValueError(f"bad_scans: {settings.bad_scans} for {n} poses")
    rng = np.random.default_rng((run.settings.seed, 1))
    rep, pitch = run.settings.repeatability, settings.pitch_scale
    clouds, centres = _clouds(run.true, train.observations.q, rep, pitch, rng)
    picked = np.sort(rng.choice(n, settings.bad_scans, replace=False))
    bad: dict[str, BadScanKind] = {}
    for k, j in enumerate(picked):
        kind = BAD_SCAN_KINDS[k % len(BAD_SCAN_KINDS)]
        clouds[j] = bad_cloud(kind, clouds[j], centres[j])
        bad[train.ids[j]] = kind
    scans = _scan_data(train, clouds, folder, settings, {"bad_scans": dict(bad)})
    held = None
    if run.holdout is not None and holdout_folder is not None:
        held_clouds, _ = _clouds(run.true, run.holdout.observations.q, rep, pitch, rng)
        held = _scan_data(run.holdout, held_clouds, holdout_folder, settings, {})
    return SimulatedScans(scans, held, bad)
