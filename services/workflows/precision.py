"""Each parameter's σ from a set of poses before measuring, and the parameters left too loose."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from libcal import CellModel, FloatArray
from libcal.identification import (
    CalibrationResult,
    ParameterPrecision,
    SigmaWarning,
    predict_precision,
    sigma_warnings,
)

#: Default thresholds of the σ check: 1 mm for lengths, 2e-3 rad (≈ 6.9′) for angles — loose
#: enough that a planned pose set of the shipped cells passes (its largest σ is about 0.6 mm and
#: 5e-4 rad), tight enough to name a parameter the poses leave undetermined.
MAX_LENGTH_SIGMA = 1.0
MAX_ANGLE_SIGMA = 2e-3


@dataclass(frozen=True)
class SigmaLimits:
    """The σ a parameter may have: ``length`` mm (a, d, T_S_B translation, c_E), ``angle`` rad."""

    length: float = MAX_LENGTH_SIGMA
    angle: float = MAX_ANGLE_SIGMA

    def __post_init__(self) -> None:
        if not (self.length > 0 and self.angle > 0):
            raise ValueError(
                f"max-length-sigma, max-angle-sigma: must be positive, got {self.length}, {self.angle}"
            )

    def warnings(self, names: Sequence[str], std: FloatArray) -> tuple[SigmaWarning, ...]:
        """The parameters ``names`` (k,) whose σ ``std`` (k,) is over these limits, worst first."""
        return sigma_warnings(names, std, self.length, self.angle)


@dataclass(frozen=True)
class PoseCheck:
    """The σ predicted for a pose set, and the parameters over the limits (worst first)."""

    precision: ParameterPrecision
    limits: SigmaLimits
    warnings: tuple[SigmaWarning, ...]

    @property
    def ok(self) -> bool:
        """Whether every identified parameter's σ is within the limits."""
        return not self.warnings


def check_poses(cell: CellModel, q: FloatArray, sigma: float, limits: SigmaLimits) -> PoseCheck:
    """Predict each parameter's σ from poses ``q`` (N, n) rad at ``sigma`` mm per axis in ``cell``.

    Raises
    ------
    ValueError
        Bad shapes, or poses too alike to separate ``T_S_B`` from ``c_E``.
    """
    precision = predict_precision(cell, q, sigma)
    return PoseCheck(precision, limits, limits.warnings(precision.names, precision.std))


def result_warnings(result: CalibrationResult, limits: SigmaLimits) -> tuple[SigmaWarning, ...]:
    """The estimated parameters of a calibration whose fitted σ exceeds ``limits``."""
    names = result.parameter_names
    std = result.std[[names.index(n) for n in result.identified]]
    return limits.warnings(result.identified, std)
