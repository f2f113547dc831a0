"""Assemble the report's page from a result document and the figures computed from its
measurements (:class:`~services.workflows.report_figures.ReportFigures`); nothing is estimated here."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from jinja2 import Environment, FileSystemLoader, select_autoescape

from schemas.calibration import CalibrationResultDocument
from services.report import _content, _plots
from services.workflows.report_figures import ReportFigures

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


def _parameters(doc: CalibrationResultDocument) -> list[ParameterRow]:
    reasons = {f.name: f.reason for f in doc.fixed}
    return [
        ParameterRow(p.name, unit_of(p.name), p.delta, p.std, reasons.get(p.name, "identified"))
        for p in doc.parameters
    ]


def render_report(
    doc: CalibrationResultDocument,
    figures: ReportFigures | None = None,
    *,
    title: str,
    info: Mapping[str, Any] | None = None,
) -> str:
    """The HTML page of ``doc`` (sections :data:`SECTIONS`), printable on A4. It estimates
    nothing: what is not in the document comes computed in ``figures``.

    Parameters
    ----------
    figures : the measured figures (:func:`services.workflows.report_figures.report_figures`),
        or None: the document's own content only.
    info : traceability fields (operator, scanner, sphere_serial, sphere_certified_diameter_mm,
        temperature_c) over those of the fitting dataset's metadata.
    """
    figures = figures or ReportFigures()
    lengths = np.array([np.linalg.norm(r.residual_S) for r in doc.residuals])
    ids = [r.id for r in doc.residuals]
    corr = np.array(doc.correlation, dtype=float)
    given = {**dict(figures.metadata), **dict(info or {})}
    dh = _content.dh_table(doc)
    frames = _content.frame_table(doc)
    context: dict[str, Any] = {
        "title": title,
        "doc": doc,
        "sections": dict(SECTIONS),
        "arcsec": _content.ARCSEC,
        "parameters": _parameters(doc),
        "generated": datetime.now(UTC).isoformat(timespec="seconds"),
        "traceability": _content.traceability(doc, given, figures.sphere_diameter),
        "checks": _content.check_table(doc),
        "before_after": list(figures.before_after),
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
        "paper": figures.paper,
        "centres_plot": None if figures.centres_E is None else _plots.centres_in_flange(*figures.centres_E),
        "rejected": figures.rejected,
    }
    return _ENV.get_template("report.html.j2").render(**context)
