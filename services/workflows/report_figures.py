"""The figures a calibration report shows that come from measurements rather than from the result
document: before/after distances on the fitting and held-out poses, the seed paper's metrics, the
sphere centres in {E}. Computed here, once (the hand-eye-only baseline is one fit, shared by every
figure); :mod:`services.report` only renders them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from libcal import CellModel, Joints, Points3
from libcal.frames import transform_points
from schemas.calibration import CalibrationResultDocument, RejectedScan
from services.io import cell_from_spec, result_from_document
from services.workflows.archived import ArchivedScans
from services.workflows.scans import PaperRow, hand_eye_only, paper_rows


@dataclass(frozen=True, eq=False)
class MeasuredPoses:
    """Measured sphere centres of a set of poses, for before/after figures.

    Attributes
    ----------
    q : (K, n) joint readings, rad; centres_S : (K, 3) measured centres in {S}, mm.
    metadata : the dataset's metadata (its traceability fields: operator, scanner, …).
    sphere_diameter : the dataset's nominal sphere diameter, mm.
    """

    q: Joints
    centres_S: Points3
    metadata: Mapping[str, Any] = field(default_factory=dict)
    sphere_diameter: float | None = None

    @classmethod
    def of_scans(cls, scans: ArchivedScans) -> MeasuredPoses:
        """The accepted scans' fitted centres at their joint readings."""
        used = scans.fitted.used
        data = scans.scans
        return cls(data.q[used], scans.fitted.centres_S, data.metadata, data.sphere_diameter)


@dataclass(frozen=True)
class ErrorRow:
    """Distances between measured and predicted centres on one set of poses, for one model, mm."""

    poses: str
    model: str
    n: int
    mean: float
    rms: float
    max: float


def error_row(poses: str, model_label: str, model: CellModel, q: Joints, centres_S: Points3) -> ErrorRow:
    """The distances of ``model``'s predicted centres from the measured ``centres_S`` ``(K, 3)`` mm."""
    d = np.linalg.norm(model.predict_centres(q) - centres_S, axis=1)
    return ErrorRow(
        poses, model_label, len(d), float(d.mean()), float(np.sqrt((d**2).mean())), float(d.max())
    )


def centres_in_E(model: CellModel, q: Joints, centres_S: Points3) -> Points3:
    """Centres in {S} ``(K, 3)`` mapped into {E} with ``model`` at joint readings ``q`` ``(K, n)``."""
    T_E_S = np.linalg.inv(model.T_S_E(q))
    return transform_points(T_E_S, centres_S)


@dataclass(frozen=True, eq=False)
class ReportFigures:
    """What the report shows beyond the result document.

    Attributes
    ----------
    before_after : distances (mm) of the nominal, hand-eye-only and calibrated models on the
        fitting and held-out poses given.
    paper : the seed paper's Section IV-A rows on the raw scans, or None without scans.
    rejected : the scans left out.
    centres_E : ``(before, after)`` the fitted centres in {E} ``(K, 3)`` mm under the
        hand-eye-only and the calibrated model, or None without scans.
    metadata, sphere_diameter : the fitting dataset's traceability fields and nominal sphere
        diameter (mm), where a fitting set was given.
    """

    before_after: tuple[ErrorRow, ...] = ()
    paper: tuple[PaperRow, ...] | None = None
    rejected: tuple[RejectedScan, ...] = ()
    centres_E: tuple[Points3, Points3] | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)
    sphere_diameter: float | None = None


def _before_after(
    prior: CellModel,
    calibrated: CellModel,
    hand_eye: CellModel | None,
    fit: MeasuredPoses | None,
    held: MeasuredPoses | None,
) -> tuple[ErrorRow, ...]:
    rows: list[ErrorRow] = []
    for label, poses in (("fitting poses", fit), ("held-out poses", held)):
        if poses is None:
            continue
        rows.append(error_row(label, "nominal (prior as given)", prior, poses.q, poses.centres_S))
        if hand_eye is not None:
            rows.append(error_row(label, "nominal DH, hand-eye fitted", hand_eye, poses.q, poses.centres_S))
        rows.append(error_row(label, "calibrated", calibrated, poses.q, poses.centres_S))
    return tuple(rows)


def report_figures(
    doc: CalibrationResultDocument,
    scans: ArchivedScans | None = None,
    fit: MeasuredPoses | None = None,
    held: MeasuredPoses | None = None,
) -> ReportFigures:
    """The report's measured figures of ``doc``.

    Parameters
    ----------
    scans : the raw scans of the fit (the paper's metrics, the centres-in-{E} plot, and their
        fitted centres as the fitting poses), or None.
    fit : measured centres of the fitting poses where there are no scans, or None.
    held : measured centres of held-out poses, or None.

    The hand-eye-only baseline (nominal DH, ``T_S_B`` and ``c_E`` fitted to the fitting centres)
    is fitted once; where the poses are too few for it, the prior stands in for it in the
    before/after rows and the plot, and the paper's table has no such row.

    Raises
    ------
    ValueError
        Both ``scans`` and ``fit`` given (the scans' centres are the fitting poses).
    """
    if scans is not None and fit is not None:
        raise ValueError("report: give the raw scans or the fitting centres, not both")
    if scans is not None:
        fit = MeasuredPoses.of_scans(scans)
    prior, calibrated = cell_from_spec(doc.prior), cell_from_spec(doc.calibrated)
    if fit is None:
        return ReportFigures(before_after=_before_after(prior, calibrated, None, None, held))
    hand_eye = hand_eye_only(prior, fit.q, fit.centres_S)
    baseline = prior if hand_eye is None else hand_eye
    rows = _before_after(prior, calibrated, baseline, fit, held)
    if scans is None:
        return ReportFigures(rows, metadata=dict(fit.metadata), sphere_diameter=fit.sphere_diameter)
    result, _ = result_from_document(doc)
    return ReportFigures(
        rows,
        paper=paper_rows(result, scans.scans, scans.fitted, hand_eye),
        rejected=scans.fitted.rejected,
        centres_E=(
            centres_in_E(baseline, fit.q, fit.centres_S),
            centres_in_E(calibrated, fit.q, fit.centres_S),
        ),
        metadata=dict(fit.metadata),
        sphere_diameter=fit.sphere_diameter,
    )
