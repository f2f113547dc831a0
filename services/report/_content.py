"""The acceptance report's tables: absolute calibrated values with σ in the user's units, before and
after on the same poses, residual components, flags, and every check with its limit and unit.

Angles are shown in degrees (absolute values) and arcseconds (changes and σ) beside radians;
lengths in mm. σ of T_S_B is that of its twist in {B} (the parameters dBx … deltaBz).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from libcal import FloatArray
from libcal.frames import matrix_to_rotvec
from schemas.calibration import CalibrationResultDocument
from services.io import cell_from_spec, result_content_sha256

#: Arcseconds per radian.
ARCSEC = 180.0 / np.pi * 3600.0
#: |correlation| at or above which two identified parameters are flagged as not separable.
CORRELATION_FLAG = 0.95
#: Units of the acceptance checks (``libcal.verification.evaluate_acceptance``'s names).
CHECK_UNITS: Mapping[str, str] = {
    "converged": "1 = yes",
    "holdout_rms": "mm",
    "holdout_max": "mm",
    "residual_rms": "mm",
    "condition_number": "1",
    "paper_e": "mm",
    "paper_std": "mm",
}
#: The metadata keys of a dataset (or the report's options) shown in the traceability block.
TRACE_KEYS: tuple[tuple[str, str], ...] = (
    ("operator", "operator"),
    ("scanner", "scanner (model, serial)"),
    ("scanner_serial", "scanner serial"),
    ("sphere_serial", "sphere serial"),
    ("sphere_certified_diameter_mm", "sphere certified diameter, mm"),
    ("temperature_c", "temperature, °C"),
)


def _stds(doc: CalibrationResultDocument) -> dict[str, float | None]:
    return {p.name: p.std for p in doc.parameters}


@dataclass(frozen=True)
class DHEntry:
    """One entry of the DH table: nominal, calibrated, change, σ; angles also in deg and arcsec."""

    joint: int
    quantity: str
    angle: bool
    nominal: float
    calibrated: float
    std: float | None

    @property
    def delta(self) -> float:
        return self.calibrated - self.nominal

    @property
    def flagged(self) -> bool:
        """σ larger than the change: the change is not resolved by the data."""
        return self.std is not None and self.std > abs(self.delta)


def dh_table(doc: CalibrationResultDocument) -> list[DHEntry]:
    """Every modified-DH entry of the calibrated robot beside the prior's, with its σ (rows 1..n)."""
    cal, nom = doc.calibrated.robot.rows, doc.prior.robot.rows
    std = _stds(doc)
    out = []
    for i, (c, p) in enumerate(zip(cal, nom, strict=True)):
        for quantity, name, angle, key in (
            ("a", f"a{i}", False, "a_mm"),
            ("alpha", f"alpha{i}", True, "alpha_rad"),
            ("d", f"d{i + 1}", False, "d_mm"),
            ("theta offset", f"theta{i + 1}", True, "theta_offset_rad"),
        ):
            out.append(DHEntry(i + 1, quantity, angle, getattr(p, key), getattr(c, key), std.get(name)))
    return out


@dataclass(frozen=True)
class FrameRow:
    """One component of T_S_B or c_E: prior, calibrated (absolute), σ."""

    name: str
    unit: str
    prior: float
    calibrated: float
    std: float | None


def _pose_rows(
    label: str, prior: FloatArray, calibrated: FloatArray, std: dict[str, float | None]
) -> list[FrameRow]:
    rows = [
        FrameRow(f"{label} {axis}", "mm", float(prior[k, 3]), float(calibrated[k, 3]), std.get(f"dB{axis}"))
        for k, axis in enumerate("xyz")
    ]
    rv_p, rv_c = matrix_to_rotvec(prior[:3, :3]), matrix_to_rotvec(calibrated[:3, :3])
    rows += [
        FrameRow(
            f"{label} rotation vector {axis}", "rad", float(rv_p[k]), float(rv_c[k]), std.get(f"deltaB{axis}")
        )
        for k, axis in enumerate("xyz")
    ]
    return rows


def frame_table(doc: CalibrationResultDocument) -> list[FrameRow]:
    """T_S_B (translation mm, rotation vector rad) and c_E (mm), prior beside calibrated, with σ."""
    cal, pri = cell_from_spec(doc.calibrated), cell_from_spec(doc.prior)
    std = _stds(doc)
    rows = _pose_rows("T_S_B", pri.T_S_B, cal.T_S_B, std)
    rows += [
        FrameRow(f"c_E {axis}", "mm", float(pri.c_E[k]), float(cal.c_E[k]), std.get(f"cE{axis}"))
        for k, axis in enumerate("xyz")
    ]
    return rows


@dataclass(frozen=True)
class ResidualRow:
    """A pose's residual (measured − predicted by the calibrated model) in {S}, mm."""

    id: str
    x: float
    y: float
    z: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm([self.x, self.y, self.z]))


def residual_table(doc: CalibrationResultDocument) -> list[ResidualRow]:
    """One row per fitted pose: the residual's x, y, z in {S} (mm)."""
    return [ResidualRow(r.id, *map(float, r.residual_S)) for r in doc.residuals]


def correlation_flags(doc: CalibrationResultDocument) -> list[tuple[str, str, float]]:
    """Pairs of identified parameters with |correlation| ≥ :data:`CORRELATION_FLAG`, strongest first."""
    corr = np.array(doc.correlation, dtype=float)
    names = list(doc.identified)
    pairs = [
        (names[i], names[j], float(corr[i, j]))
        for i in range(len(names))
        for j in range(i + 1, len(names))
        if abs(corr[i, j]) >= CORRELATION_FLAG
    ]
    return sorted(pairs, key=lambda p: -abs(p[2]))


@dataclass(frozen=True)
class CheckRow:
    """An acceptance check as the report prints it."""

    name: str
    value: float
    limit: float
    unit: str
    passed: bool


def check_table(doc: CalibrationResultDocument) -> list[CheckRow]:
    """Every acceptance check with its value, limit (pass when value ≤ limit; ``converged`` = 1) and unit."""
    if doc.acceptance is None:
        return []
    return [
        CheckRow(c.name, c.value, c.limit, CHECK_UNITS.get(c.name, "—"), c.passed)
        for c in doc.acceptance.checks
    ]


def traceability(
    doc: CalibrationResultDocument, given: Mapping[str, object], sphere_diameter: float | None
) -> list[tuple[str, str]]:
    """The traceability block: robot model and its source, cell, calibration id and digests,
    software, and the operator / scanner / sphere / temperature fields where ``given`` has them
    (a dataset's metadata, overridden by the report's options); "—" where not."""
    robot = doc.prior.robot
    source = robot.metadata.get("source", "—")
    stored = f"{doc.cell_id}, version {doc.version}" if doc.cell_id and doc.version else "not stored"
    rows = [
        ("robot model", f"{robot.name}" + (f" — {robot.description}" if robot.description else "")),
        ("robot model source", str(source)),
        ("cell", doc.cell_id or "—"),
        ("calibration", stored),
        ("calibration SHA-256 (content)", result_content_sha256(doc)),
        ("dataset SHA-256", doc.dataset_sha256),
        ("method", doc.method),
        ("computed", doc.created.isoformat()),
        ("software", f"libcal {doc.software_version}"),
        ("sphere nominal diameter, mm", "—" if sphere_diameter is None else f"{sphere_diameter:g}"),
    ]
    rows += [
        (label, str(given[key]) if given.get(key) not in (None, "") else "—") for key, label in TRACE_KEYS
    ]
    return rows
