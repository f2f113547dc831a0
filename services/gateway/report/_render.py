"""Assemble the report's content from a result document (and, when available, its scans)."""

from __future__ import annotations

from dataclasses import dataclass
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
from services.gateway.report import _plots
from services.gateway.verification import ArchivedScans
from services.io import result_from_document
from services.workflows import paper_rows

_ENV = Environment(
    loader=FileSystemLoader(Path(__file__).parent),
    autoescape=select_autoescape(["html", "j2"]),
    trim_blocks=True,
)
_RAD_PREFIXES = ("alpha", "theta", "deltaB")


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
        ParameterRow(
            p.name,
            unit_of(p.name),
            p.delta,
            p.std,
            reasons.get(p.name, "identified"),
        )
        for p in doc.parameters
    ]


def centres_in_E(model: CellModel, q: FloatArray, centres_S: FloatArray) -> FloatArray:
    """Centres in {S} ``(K, 3)`` mapped into {E} with ``model`` at joint readings ``q`` ``(K, n)``."""
    T_E_S = np.linalg.inv(model.T_S_E(q))
    return transform_points(T_E_S, centres_S)


def _scan_section(doc: CalibrationResultDocument, scans: ArchivedScans) -> dict[str, Any]:
    result, _ = result_from_document(doc)
    fitted = scans.fitted
    q = scans.scans.q[fitted.used]
    context: dict[str, Any] = {"paper": paper_rows(result, scans.scans, fitted), "rejected": fitted.rejected}
    try:
        before = calibrate_identified(Observations(q, fitted.centres_S), result.prior, estimate=[]).model
    except ValueError:
        before = result.prior
    context["centres_plot"] = _plots.centres_in_flange(
        centres_in_E(before, q, fitted.centres_S), centres_in_E(result.model, q, fitted.centres_S)
    )
    return context


def render_report(doc: CalibrationResultDocument, scans: ArchivedScans | None, *, title: str) -> str:
    """The HTML page of ``doc``: parameters with σ and reasons, held-out figures and verdict, the
    paper's Section IV-A metrics before/after and the centres-in-{E} plot (when ``scans`` are
    given), residuals per pose, their histogram, and the correlation matrix."""
    lengths = np.array([np.linalg.norm(r.residual_S) for r in doc.residuals])
    ids = [r.id for r in doc.residuals]
    corr = np.array(doc.correlation, dtype=float)
    context: dict[str, Any] = {
        "title": title,
        "doc": doc,
        "parameters": _parameters(doc),
        "generated": datetime.now(UTC).isoformat(timespec="seconds"),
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
