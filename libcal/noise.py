"""Noise conventions shared by simulation and estimation."""

from __future__ import annotations

#: For isotropic Gaussian position scatter of σ per axis, ISO 9283 repeatability RP = l̄ + 3·S_l
#: with l the distance from the mean: l̄ = 1.596σ, S_l = 0.673σ, so RP ≈ 3.615σ.
ISO9283_RP_PER_SIGMA = 3.615


def repeatability_sigma(rp: float) -> float:
    """Per-axis σ (mm) of the flange position scatter for an ISO 9283 repeatability ``rp`` (mm)."""
    if rp < 0:
        raise ValueError(f"repeatability: must be ≥ 0 mm, got {rp}")
    return rp / ISO9283_RP_PER_SIGMA
