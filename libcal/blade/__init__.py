"""Turbine blades: parametric airfoil blades as meshes in {W}, mesh checks, and grinding paths."""

from libcal.blade._airfoil import chord_position, section_points
from libcal.blade._generator import (
    AVIATION_SPEC,
    NUCLEAR_SPEC,
    Blade,
    BladeSpec,
    aviation_blade,
    blade_surface,
    blade_surface_frames,
    box_mesh,
    make_blade,
    nuclear_blade,
)
from libcal.blade._mesh import LARGEST_PLAUSIBLE_MM, SMALLEST_PLAUSIBLE_MM, Mesh, sample_surface
from libcal.blade._path import (
    MAX_RASTER_WAYPOINTS,
    PRESSURE,
    SUCTION,
    GrindingPath,
    contact_frames,
    raster_path,
    raster_waypoint_count,
)

__all__ = [
    "AVIATION_SPEC",
    "LARGEST_PLAUSIBLE_MM",
    "MAX_RASTER_WAYPOINTS",
    "NUCLEAR_SPEC",
    "PRESSURE",
    "SMALLEST_PLAUSIBLE_MM",
    "SUCTION",
    "Blade",
    "BladeSpec",
    "GrindingPath",
    "Mesh",
    "aviation_blade",
    "blade_surface",
    "blade_surface_frames",
    "box_mesh",
    "chord_position",
    "contact_frames",
    "make_blade",
    "nuclear_blade",
    "raster_path",
    "raster_waypoint_count",
    "sample_surface",
    "section_points",
]
