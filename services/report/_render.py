"""Assemble the report's content from a result document (and, when available, its scans and the
measured centres of its poses and of held-out poses)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from jinja2 import Environment, FileSystemLoader, select_autoescape

from libcal import CellModel
from libcal._validation import FloatArray
from libcal.frames import transform_points
from libcal.identification import Observations, calibrate_identified
from schemas.calibration import CalibrationResultDocument
from services.report import _content, _plots
from services.workflows.archived import ArchivedScans
from services.io import cell_from_spec, result_from_document
from services.workflows import paper_rows

_ENV = Environment(
    loader=FileSystemLoader(Path(__file__).parent),
    autoescape=select_autoescape(["html", "j2"]),
    trim_blocks=True,
)
_RAD_PREFIXES = ("alpha", "theta", "beta", "deltaB")

#: The report's sections in page order: (element id, heading). A test renders every one.
SECTIONS: tuple[tuple[str, str], ...] = (
    ("traceability", "Traceability"),
    ("verdict", "Verdict"),
    ("fit", "Fit"),
    ("before-after", "Before and after, on the same poses (mm)"),
    ("dh", "Calibrated kinematics: the modified-DH table"),
    ("frames", "Scanner to base (T_S_B) and sphere centre on the flange (c_E)"),
    ("flags", "Flags"),
    ("holdout", "Held-out figures (mm, against measured centres)"),
    ("paper", "The seed paper's Section IV-A metrics (mm)"),
    ("residuals", "Residuals per pose (measured − calibrated, in {S}, mm)"),
    ("plots", "Plots"),
    ("parameters", "Parameters (Δ from the prior, one-σ)"),
    ("signature", "Acceptance"),
)


def unit_of(name: str) -> str:
    """The unit of parameter ``name``: rad for angles, mm otherwise."""
    return "rad" if name.startswith(_RAD_PREFIXES) else "mm"


@dataclass(frozen=True)
class ParameterRow:
    """One parameter line of the report."""

    name: str
    unit: str
    delta: float
    std: float | None
    status: str


@dataclass(frozen=True, eq=False)
class MeasuredPoses:
    """Measured sphere centres of a set of poses, for before/after figures.

    Attributes
    ----------
    q : (K, n) joint readings, rad; centres_S : (K, 3) measured centres in {S}, mm.
    metadata : the dataset's metadata (its traceability fields: operator, scanner, …).
    sphere_diameter : the dataset's nominal sphere diameter, mm.
    """

    q: FloatArray
    centres_S: FloatArray
    metadata: Mapping[str, Any] = field(default_factory=dict)
    sphere_diameter: float | None = None


def _parameters(doc: CalibrationResultDocument) -> list[ParameterRow]:
    reasons = {f.name: f.reason for f in doc.fixed}
    return [
        ParameterRow(p.name, unit_of(p.name), p.delta, p.std, reasons.get(p.name, "identified"))
        for p in doc.parameters
    ]


def centres_in_E(model: CellModel, q: FloatArray, centres_S: FloatArray) -> FloatArray:
    """Centres in {S} ``(K, 3)`` mapped into {E} with ``model`` at joint readings ``q`` ``(K, n)``."""
    T_E_S = np.linalg.inv(model.T_S_E(q))
    return transform_points(T_E_S, centres_S)


def _hand_eye_only(prior: CellModel, q: FloatArray, centres_S: FloatArray) -> CellModel:
    """The nominal robot with T_S_B and c_E fitted to these centres (the prior where it cannot be)."""
    try:
        return calibrate_identified(Observations(q, centres_S), prior, estimate=[]).model
    except ValueError:
        return prior


def _scan_section(doc: CalibrationResultDocument, scans: ArchivedScans) -> dict[str, Any]:
    result, _ = result_from_document(doc)
    fitted = scans.fitted
    q = scans.scans.q[fitted.used]
    context: dict[str, Any] = {"paper": paper_rows(result, scans.scans, fitted), "rejected": fitted.rejected}
    before = _hand_eye_only(result.prior, q, fitted.centres_S)
    context["centres_plot"] = _plots.centres_in_flange(
        centres_in_E(before, q, fitted.centres_S), centres_in_E(result.model, q, fitted.centres_S)
    )
    return context


def before_after(
    doc: CalibrationResultDocument, fit: MeasuredPoses | None, held: MeasuredPoses | None
) -> list[_content.ErrorRow]:
    """Nominal (the prior as given, and with only T_S_B and c_E fitted) against calibrated, on the
    fitting poses and on held-out poses, where their centres are given."""
    calibrated, prior = cell_from_spec(doc.calibrated), cell_from_spec(doc.prior)
    rows: list[_content.ErrorRow] = []
    hand_eye = None
    if fit is not None:
        hand_eye = _hand_eye_only(prior, fit.q, fit.centres_S)
    for label, poses in (("fitting poses", fit), ("held-out poses", held)):
        if poses is None:
            continue
        rows.append(_content.error_row(label, "nominal (prior as given)", prior, poses.q, poses.centres_S))
        if hand_eye is not None:
            rows.append(
                _content.error_row(label, "nominal DH, hand-eye fitted", hand_eye, poses.q, poses.centres_S)
            )
        rows.append(_content.error_row(label, "calibrated", calibrated, poses.q, poses.centres_S))
    return rows


def render_report(
    doc: CalibrationResultDocument,
    scans: ArchivedScans | None,
    *,
    title: str,
    fit: MeasuredPoses | None = None,
    held: MeasuredPoses | None = None,
    info: Mapping[str, Any] | None = None,
) -> str:
    """The HTML page of ``doc`` (sections :data:`SECTIONS`), printable on A4.

    Parameters
    ----------
    scans : the raw scans of the fit (the paper's metrics, the centres-in-{E} plot), or None.
    fit, held : measured centres of the fitting and of held-out poses (before/after), or None;
        with ``scans`` and no ``fit``, the fitted centres of the scans.
    info : traceability fields (operator, scanner, sphere_serial, sphere_certified_diameter_mm,
        temperature_c) over those of the fitting dataset's metadata.
    """
    if fit is None and scans is not None:
        used = scans.fitted.used
        fit = MeasuredPoses(
            scans.scans.q[used], scans.fitted.centres_S, scans.scans.metadata, scans.scans.sphere_diameter
        )
    lengths = np.array([np.linalg.norm(r.residual_S) for r in doc.residuals])
    ids = [r.id for r in doc.residuals]
    corr = np.array(doc.correlation, dtype=float)
    given = {**(dict(fit.metadata) if fit is not None else {}), **dict(info or {})}
    dh = _content.dh_table(doc)
    frames = _content.frame_table(doc)
    context: dict[str, Any] = {
        "title": title,
        "doc": doc,
        "sections": dict(SECTIONS),
        "arcsec": _content.ARCSEC,
        "parameters": _parameters(doc),
        "generated": datetime.now(UTC).isoformat(timespec="seconds"),
        "traceability": _content.traceability(doc, given, None if fit is None else fit.sphere_diameter),
        "checks": _content.check_table(doc),
        "before_after": before_after(doc, fit, held),
        "dh": dh,
        "frames": frames,
        "sigma_flags": [e for e in dh if e.flagged]
        + [f for f in frames if f.std is not None and f.std > abs(f.calibrated - f.prior)],
        "correlation_flags": _content.correlation_flags(doc),
        "correlation_limit": _content.CORRELATION_FLAG,
        "residual_rows": _content.residual_table(doc),
        "residual_plot": _plots.residuals_per_pose(ids, lengths) if len(lengths) else None,
        "histogram_plot": _plots.error_histogram(lengths) if len(lengths) else None,
        "correlation_plot": _plots.correlation_matrix(list(doc.identified), corr) if corr.size else None,
        "paper": None,
        "centres_plot": None,
        "rejected": (),
    }
    if scans is not None:
        context.update(_scan_section(doc, scans))
    return _ENV.get_template("report.html.j2").render(**context)
