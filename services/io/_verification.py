"""Verification objects of libcal ↔ their contracts: thresholds, verdicts, figures, reports."""

from __future__ import annotations

import math
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path

from libcal.verification import (
    AcceptanceThresholds,
    AcceptanceVerdict,
    CalibrationComparison,
    CrossValidation,
    PredictionFigures,
    Recheck,
)
from schemas.verification import (
    AcceptanceRecord,
    AcceptanceThresholdsFile,
    CalibrationRef,
    ComparisonReport,
    Figures,
    HoldoutRecord,
    RecheckReport,
)
from schemas.verification import AcceptanceThresholds as ThresholdsSpec
from services.io._documents import load_document


def thresholds_from_spec(spec: ThresholdsSpec) -> AcceptanceThresholds:
    """libcal's thresholds from a validated spec (or thresholds file)."""
    return AcceptanceThresholds(**spec.model_dump(include=set(ThresholdsSpec.model_fields)))


def thresholds_to_spec(thresholds: AcceptanceThresholds) -> ThresholdsSpec:
    """The spec of libcal's thresholds (every field given)."""
    return ThresholdsSpec.model_validate(thresholds.as_dict())


def load_thresholds(path: Path) -> AcceptanceThresholds:
    """Read a thresholds file (``grindcell.acceptance-thresholds/1``); errors name file and field."""
    return thresholds_from_spec(load_document(path, AcceptanceThresholdsFile))


def acceptance_record(verdict: AcceptanceVerdict, evaluated: datetime | None = None) -> AcceptanceRecord:
    """The verdict as recorded in a result document; ``evaluated`` defaults to now (UTC)."""
    return AcceptanceRecord.model_validate(
        {
            "accepted": verdict.accepted,
            "checks": [asdict(c) for c in verdict.checks],
            "thresholds": thresholds_to_spec(verdict.thresholds),
            "evaluated": evaluated or datetime.now(UTC),
        }
    )


def figures_to_spec(figures: PredictionFigures) -> Figures:
    """Held-out figures (mm) as their contract."""
    return Figures.model_validate(asdict(figures))


def recheck_report(
    check: Recheck, calibration: CalibrationRef, dataset_sha256: str, sigma: float
) -> RecheckReport:
    """The re-check of ``calibration`` on the dataset with digest ``dataset_sha256`` as a report."""
    return RecheckReport(
        calibration=calibration,
        dataset_sha256=dataset_sha256,
        n=check.n,
        rms=check.rms,
        chi2=check.chi2,
        dof=check.dof,
        p_value=check.p_value,
        alpha=check.alpha,
        sigma=sigma,
        drift_detected=check.drift_detected,
        offset_S=tuple(check.offset.tolist()),
        offset_sigma_S=tuple(check.offset_sigma.tolist()),
        message=check.message,
        created=datetime.now(UTC),
    )


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def comparison_report(
    cmp: CalibrationComparison, a: CalibrationRef, b: CalibrationRef, workspace: str
) -> ComparisonReport:
    """The comparison of ``b`` against ``a`` over the workspace described by ``workspace``."""
    return ComparisonReport.model_validate(
        {
            "a": a,
            "b": b,
            "parameters": [
                {"name": nm, "delta": float(d), "sigma": _finite(s), "z": _finite(z)}
                for nm, d, s, z in zip(cmp.parameter_names, cmp.delta, cmp.sigma, cmp.z, strict=True)
            ],
            "predictions": figures_to_spec(cmp.predictions),
            "workspace": workspace,
        }
    )


def holdout_record(
    kfold: CrossValidation | None,
    *,
    kfold_seed: int | None = None,
    holdout: PredictionFigures | None = None,
    holdout_dataset_sha256: str | None = None,
) -> HoldoutRecord:
    """The held-out figures a verdict was made on, as recorded in a result document."""
    data: dict[str, object] = {}
    if kfold is not None:
        data |= {
            "kfold_k": kfold.k,
            "kfold_seed": kfold_seed,
            "kfold": figures_to_spec(kfold.pooled),
            "kfold_folds": [figures_to_spec(f) for f in kfold.folds],
        }
    if holdout is not None:
        data |= {"holdout": figures_to_spec(holdout), "holdout_dataset_sha256": holdout_dataset_sha256}
    return HoldoutRecord.model_validate(data)
