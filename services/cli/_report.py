"""What the ``grindcell`` command prints: step lines on stderr, plain-text tables on stdout."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

import typer

from libcal.identification import CalibrationResult
from libcal.verification import PredictionFigures

FIGURE_HEADERS = ("n", "mean mm", "RMS mm", "p95 mm", "max mm")


class Steps:
    """Numbered progress lines on stderr: ``[2/4] calibrating … (0.4 s)``."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.start = time.perf_counter()

    def __call__(self, text: str) -> None:
        """Announce the next step."""
        self.done += 1
        elapsed = time.perf_counter() - self.start
        typer.echo(f"[{self.done}/{self.total}] {text} ({elapsed:.1f} s)", err=True)


def note(text: str) -> None:
    """A line of information or warning on stderr."""
    typer.echo(text, err=True)


def mm(x: float) -> str:
    """A length in mm for a table: fixed point down to 1 µm, scientific below."""
    return f"{x:.4f}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def format_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text table: first column left-aligned, the others right-aligned."""
    widths = [max(len(r[i]) for r in [headers, *rows]) for i in range(len(headers))]

    def line(cells: Sequence[str]) -> str:
        first, *rest = cells
        out = [first.ljust(widths[0]), *(c.rjust(w) for c, w in zip(rest, widths[1:], strict=True))]
        return "  ".join(out).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def figure_cells(figures: PredictionFigures) -> list[str]:
    """The cells of :data:`FIGURE_HEADERS` for ``figures``."""
    return [str(figures.n), mm(figures.mean), mm(figures.rms), mm(figures.p95), mm(figures.max)]


def figures_json(figures: PredictionFigures) -> dict[str, float | int]:
    """``figures`` as a JSON object (mm)."""
    return asdict(figures)


def _converged(result: CalibrationResult) -> str:
    """``yes: …`` / ``no: …`` for an iterated method; a one-step one's message says "not iterated"."""
    if not result.iterated:
        return result.message
    return f"{'yes' if result.converged else 'no'}: {result.message}"


def _finite(x: float) -> float | None:
    """``x``, or None for NaN/inf (not JSON)."""
    return x if math.isfinite(x) else None


def calibration_json(result: CalibrationResult) -> dict[str, Any]:
    """What :func:`calibration_summary` says, as ``--json`` data (mm): method, parameters, fit,
    convergence, the parameters held and why, the poses left out as gross errors."""
    return {
        "method": result.method,
        "identified": list(result.identified),
        "parameters": len(result.parameter_names),
        "rank": result.rank,
        "condition_number": _finite(result.condition_number),
        "fit_rms": result.rms,
        "poses": len(result.residuals) - len(result.outliers),
        "expected_holdout_rms": _finite(result.expected_holdout_rms),
        "iterated": result.iterated,
        "converged": result.converged,
        "iterations": result.iterations,
        "message": result.message,
        "fixed": [{"name": f.name, "reason": f.reason} for f in result.fixed],
        "outliers": [{"index": o.index, "reason": o.reason} for o in result.outliers],
    }


def calibration_summary(result: CalibrationResult) -> str:
    """A few lines on what a calibration did: method, parameters, fit, and why some are fixed."""
    cond = result.condition_number
    lines = [
        f"method       {result.method}",
        f"identified   {len(result.identified)} of {len(result.parameter_names)} parameters"
        f" (rank {result.rank}, condition number {cond:.3g})",
        f"fit RMS      {mm(result.rms)} mm over {len(result.residuals) - len(result.outliers)} poses"
        + (
            f"; expected held-out RMS {mm(result.expected_holdout_rms)} mm (Cramér–Rao bound, these poses)"
            if math.isfinite(result.expected_holdout_rms)
            else ""
        ),
        f"converged    {_converged(result)}",
    ]
    by_reason: dict[str, list[str]] = {}
    for f in result.fixed:
        by_reason.setdefault(f.reason, []).append(f.name)
    for reason, names in by_reason.items():
        lines.append(f"fixed        {', '.join(names)}: {reason}")
    lines += [f"outlier      pose {o.index}: {o.reason}" for o in result.outliers]
    return "\n".join(lines)
