"""Verification contracts: acceptance thresholds and verdicts, held-out figures, re-check and
comparison reports."""

from __future__ import annotations

from typing import Final, Literal

from pydantic import (
    AwareDatetime,
    Field,
    FiniteFloat,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
)

from schemas._base import Document, StrictModel
from schemas.geometry import Vector3

THRESHOLDS_SCHEMA_ID: Final = "grindcell.acceptance-thresholds/1"
RECHECK_SCHEMA_ID: Final = "grindcell.recheck-report/1"
COMPARISON_SCHEMA_ID: Final = "grindcell.calibration-comparison/1"

_OFF = " Null disables the check."


class AcceptanceThresholds(StrictModel):
    """Limits a calibration must meet to be accepted (mm unless stated).

    The defaults are libcal's (``libcal.verification.AcceptanceThresholds``, a test keeps them
    equal); a field left out keeps its default, a field given as null disables that check.
    """

    holdout_rms_max: PositiveFloat | None = Field(
        default=0.08, description="Held-out RMS against measured centres (noise included), mm." + _OFF
    )
    holdout_max_max: PositiveFloat | None = Field(
        default=0.25, description="Largest held-out error against measured centres, mm." + _OFF
    )
    residual_rms_max: PositiveFloat | None = Field(
        default=0.08, description="RMS of the fit residuals, mm." + _OFF
    )
    condition_number_max: PositiveFloat | None = Field(
        default=1e4, description="Condition number of the column-scaled Jacobian." + _OFF
    )
    paper_e_max: PositiveFloat | None = Field(
        default=0.05, description="Seed eq. (27) diameter deviation e, mm (when supplied)." + _OFF
    )
    paper_std_max: PositiveFloat | None = Field(
        default=0.06, description="Seed eq. (28) e_std, mm (when supplied)." + _OFF
    )


class AcceptanceThresholdsFile(Document, AcceptanceThresholds):
    """A thresholds file for ``grindcell verify --thresholds-file``."""

    schema_id: Literal["grindcell.acceptance-thresholds/1"] = THRESHOLDS_SCHEMA_ID


class AcceptanceCheck(StrictModel):
    """One check of an acceptance: the measured value, its limit, and whether it passed."""

    name: str = Field(description="E.g. 'converged', 'holdout_rms', 'residual_rms'.")
    value: FiniteFloat
    limit: FiniteFloat
    passed: bool


class AcceptanceRecord(StrictModel):
    """The go/no-go verdict of a calibration, with every check and the thresholds used."""

    accepted: bool
    checks: tuple[AcceptanceCheck, ...]
    thresholds: AcceptanceThresholds
    evaluated: AwareDatetime = Field(description="When the verdict was made (ISO 8601, zoned).")


class Figures(StrictModel):
    """Distances between predicted and reference sphere centres in {S} over n poses, mm."""

    n: PositiveInt
    mean: NonNegativeFloat
    rms: NonNegativeFloat
    p95: NonNegativeFloat
    max: NonNegativeFloat


class HoldoutRecord(StrictModel):
    """Held-out figures of a calibration against measured centres (mm).

    ``kfold``: k-fold cross-validation of the method on the fitting dataset (each pose predicted by
    the fit that did not see it); ``holdout``: the calibrated model on a separate dataset.
    """

    kfold_k: PositiveInt | None = Field(default=None, description="Folds of the cross-validation.")
    kfold_seed: NonNegativeInt | None = Field(default=None, description="Seed of the fold shuffle.")
    kfold: Figures | None = Field(default=None, description="Pooled over every held-out pose.")
    kfold_folds: tuple[Figures, ...] = Field(default=(), description="Per fold.")
    holdout: Figures | None = None
    holdout_dataset_sha256: str | None = Field(
        default=None, pattern=r"^[0-9a-f]{64}$", description="Canonical SHA-256 of that dataset."
    )


class CalibrationRef(StrictModel):
    """Which calibration a report is about: the stored cell and version, or a file's digest."""

    cell_id: str | None = None
    version: PositiveInt | None = None
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$", description="Canonical SHA-256 of the result.")


class RecheckReport(Document):
    """Fresh scans against a stored calibration: has the cell drifted?"""

    schema_id: Literal["grindcell.recheck-report/1"] = RECHECK_SCHEMA_ID
    calibration: CalibrationRef
    dataset_sha256: str = Field(pattern=r"^[0-9a-f]{64}$", description="Of the re-check dataset.")
    n: PositiveInt = Field(description="Poses re-measured.")
    rms: NonNegativeFloat = Field(description="RMS residual length, mm.")
    chi2: NonNegativeFloat = Field(description="Mahalanobis statistic under 'nothing changed'.")
    dof: PositiveInt
    p_value: float = Field(ge=0.0, le=1.0)
    alpha: float = Field(gt=0.0, lt=1.0, description="False-alarm rate of the test.")
    sigma: PositiveFloat = Field(description="Per-axis centre noise assumed, mm.")
    drift_detected: bool
    offset_S: Vector3 = Field(description="Mean residual (measured − predicted) in {S}, mm.")
    offset_sigma_S: Vector3 = Field(description="One-σ of offset_S per axis, mm.")
    message: str
    created: AwareDatetime


class ParameterChange(StrictModel):
    """One parameter, b minus a (DH mm/rad; T_S_B twist in a's {B}; c_E mm), with its σ."""

    name: str
    delta: FiniteFloat
    sigma: NonNegativeFloat | None = Field(description="sqrt(σ_a² + σ_b²); null: not estimated.")
    z: FiniteFloat | None = Field(description="delta / sigma; |z| > 3 is beyond the noise.")


class ComparisonReport(Document):
    """Calibration b against calibration a: parameter changes and prediction differences."""

    schema_id: Literal["grindcell.calibration-comparison/1"] = COMPARISON_SCHEMA_ID
    a: CalibrationRef
    b: CalibrationRef
    parameters: tuple[ParameterChange, ...]
    predictions: Figures = Field(
        description="Distances between the two models' predicted centres over the workspace, mm."
    )
    workspace: str = Field(description="How the workspace poses were drawn.")
