"""How ``grindcell`` shows each parameter's σ: mm and rad, with degrees and arcseconds beside rad."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from libcal import FloatArray
from libcal.identification import SigmaWarning, is_angle
from services.cli._report import format_table, mm
from services.workflows import SigmaLimits


def angle_text(rad: float) -> str:
    """An angle in rad, with degrees and arcseconds beside it: ``2.00e-04 rad (0.0115°, 41.3″)``."""
    deg = float(np.rad2deg(rad))
    return f"{rad:.3g} rad ({deg:.3g}°, {deg * 3600:.3g}″)"


def sigma_text(name: str, std: float) -> str:
    """One parameter's σ in its unit: mm for lengths, rad (°, ″) for angles."""
    if not np.isfinite(std):
        return "undetermined"
    return angle_text(std) if is_angle(name) else f"{mm(std)} mm"


def sigma_table(names: Sequence[str], std: FloatArray, limits: SigmaLimits) -> str:
    """A table of each parameter's σ: value and unit (mm or rad), degrees and arcseconds beside
    rad, and ``over`` beside those over ``limits``."""
    rows = []
    for nm, s in zip(names, std, strict=True):
        angle = is_angle(nm)
        limit = limits.angle if angle else limits.length
        over = "over" if not s <= limit else ""
        if not np.isfinite(s):
            rows.append([nm, "undetermined", "", "", "", over])
        elif angle:
            deg = float(np.rad2deg(s))
            rows.append([nm, f"{s:.3g}", "rad", f"{deg:.3g}°", f"{deg * 3600:.3g}″", over])
        else:
            rows.append([nm, mm(float(s)), "mm", "", "", over])
    return format_table(["parameter", "σ", "unit", "degrees", "arcsec", "limit"], rows)


def warning_lines(warnings: Sequence[SigmaWarning], source: str) -> list[str]:
    """One ``warning:`` line per parameter over its limit, naming it, its σ and the limit."""
    return [
        f"warning: {w.name}: σ {sigma_text(w.name, w.std)} from {source} is above "
        f"{sigma_text(w.name, w.limit)}; the poses leave it poorly determined — add poses that "
        "move it (grindcell plan), or hold it with --fix"
        for w in warnings
    ]


def sigma_json(names: Sequence[str], std: FloatArray) -> list[dict[str, Any]]:
    """Each parameter's σ as JSON: name, unit (mm or rad), value (null when undetermined)."""
    return [
        {
            "name": nm,
            "unit": "rad" if is_angle(nm) else "mm",
            "sigma": float(s) if np.isfinite(s) else None,
        }
        for nm, s in zip(names, std, strict=True)
    ]
