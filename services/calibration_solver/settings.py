"""Calibration-solver settings (environment, prefix ``GRINDCELL_``)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, PositiveFloat

from libcal.fitting import SphereAcceptance
from services.cell.simulated import SimulatedCellSettings


class SolverSettings(SimulatedCellSettings):
    """The bus, timeouts of the steps of a job, where runs are archived, and the prior: the
    robot ``GRINDCELL_ROBOT_MODEL`` in ``GRINDCELL_ROBOT_SETUP`` (the cell's controller model)."""

    solver_archive_dir: Path = Field(
        default=Path("grindcell-runs"), description="Each job's dataset and clouds go to <dir>/<job_id>/."
    )
    solver_move_timeout_s: PositiveFloat = Field(default=60.0, description="Longest wait for a move, s.")
    solver_scan_timeout_s: PositiveFloat = Field(default=10.0, description="Longest wait for a scan, s.")
    solver_diameter_tolerance_mm: PositiveFloat = Field(
        default=0.1,
        description=(
            "Scan acceptance: largest |free-fit diameter − nominal|, mm. A line profiler's sphere, "
            "assembled on the uncalibrated robot's motion, carries its kinematic scale error along "
            "the sweep (docs/scanners.md): profiles jobs need more than an area scanner's 0.1."
        ),
    )

    def acceptance(self) -> SphereAcceptance:
        """The scan acceptance rule of this solver's jobs (libcal's defaults but the diameter)."""
        return SphereAcceptance(diameter_tolerance=self.solver_diameter_tolerance_mm)
