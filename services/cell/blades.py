"""The built-in blade models of the simulated cell, by name, meshed at a resolution from settings.

The scanner adapter scans one of them (the "true" blade) and the path transformer registers
against one of them (the CAD model): both build it here, from the same ``GRINDCELL_BLADE_*``
settings, so a named blade means the same mesh on both sides of the bus.
"""

from __future__ import annotations

from typing import Final

from pydantic import Field

from libcal.blade import AVIATION_SPEC, NUCLEAR_SPEC, Blade, BladeSpec, make_blade
from services.bus import BusSettings

#: Built-in blades by name.
BLADE_SPECS: Final[dict[str, BladeSpec]] = {s.name: s for s in (NUCLEAR_SPEC, AVIATION_SPEC)}


class BladeSettings(BusSettings):
    """The bus, and the mesh resolution of the built-in blades."""

    blade_n_span: int = Field(default=120, ge=2, description="Airfoil sections along the span.")
    blade_n_chord: int = Field(default=60, ge=3, description="Points per side of a section.")


def named_blade(name: str, settings: BladeSettings) -> Blade:
    """The built-in blade ``name`` meshed at ``settings``' resolution.

    Raises
    ------
    ValueError
        ``name`` is not a built-in blade.
    """
    spec = BLADE_SPECS.get(name)
    if spec is None:
        raise ValueError(f"blade: unknown model {name!r}; built-in blades are {sorted(BLADE_SPECS)}")
    return make_blade(spec, n_span=settings.blade_n_span, n_chord=settings.blade_n_chord)
