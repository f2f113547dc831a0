"""Scanner-adapter settings (environment, prefix ``GRINDCELL_``)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, PositiveFloat, PositiveInt, model_validator

from services.cell.blades import BladeSettings
from services.cell.simulated import SimulatedCellSettings


class ScannerAdapterSettings(BladeSettings, SimulatedCellSettings):
    """The bus, and which scanner: simulated (the robot adapter's cell, ``GRINDCELL_ROBOT_MODEL``
    in ``GRINDCELL_ROBOT_SETUP``) or a folder replayed file by file.

    The simulated scanner scans what the scan request's ``target`` says the simulated robot holds:
    the criterion sphere, or the built-in blade ``scanner_blade`` clamped on the flange with a
    random error (seeded by ``scanner_clamping_seed``) in the clamping fixture.
    """

    scanner_mode: Literal["simulated", "replay", "profiles", "export-folder"] = "simulated"
    scanner_replay_dir: Path | None = Field(
        default=None,
        description=(
            "Folder of point-cloud files (.ply/.pcd/.e57/.npy/.xyz/.csv/.txt; mm, {S}), "
            "one per request, by name."
        ),
    )
    scanner_pitch_scale: PositiveFloat = Field(
        default=1.0, description="Simulated: default lateral pitch multiplier (requests may override)."
    )
    scanner_seed: int = Field(default=0, description="Seeds the simulated scanner's noise.")
    scanner_blade: str = Field(default="nuclear-900", description="Simulated: the blade the robot holds.")
    scanner_clamping_seed: int = Field(
        default=0, description="Simulated: seeds the blade's true clamping error (±3 mm, ≤ 3°)."
    )
    scanner_blade_rays: tuple[PositiveInt, PositiveInt] = Field(
        default=(400, 240), description="Simulated blade scanner: ray grid (columns, rows) per view."
    )

    # export-folder: the vendor software writes one cloud per trigger (export_folder.py)
    scanner_export_dir: Path | None = Field(
        default=None, description="Export folder: where triggers are written and scans appear."
    )
    scanner_export_timeout_s: PositiveFloat = Field(
        default=2.0, description="Export folder: how long to wait for the scan file after a trigger, s."
    )
    # profiles: a line profiler swept by the robot, poses from the controller's EGM stream (profiles.py)
    scanner_egm_host: str = Field(default="127.0.0.1", description="Profiles: the EGM receiver's address.")
    scanner_egm_port: int = Field(
        default=6510, ge=0, le=65535, description="Profiles: UDP port the controller's EGM sends to."
    )
    scanner_egm_max_delay_s: PositiveFloat = Field(
        default=0.05, description="Profiles: an EGM packet later than this (s) fails the scan."
    )
    scanner_latency_s: float | None = Field(
        default=None, description="Profiles: t_robot − t_scanner, s; None: estimated from every sweep."
    )
    scanner_sweep_s: PositiveFloat = Field(default=2.5, description="Profiles: the sweep's duration, s.")
    scanner_sweep_reach_mm: PositiveFloat = Field(
        default=40.0,
        description="Profiles: how far past the laser plane the robot's sweep carries the sphere centre, mm.",
    )
    scanner_profiler_swing: tuple[tuple[float, ...], tuple[float, ...], PositiveFloat, float] | None = Field(
        default=None,
        description=(
            "Profiles, simulated profiler: None (the default) — at every scan the robot adapter "
            "sweeps about the pose (robot/sweep); else a robot that swings on its own (q_ref rad, "
            "dq rad, period s, epoch wall-clock s), the swing the EGM emulator is started with."
        ),
    )
    scanner_profiler_clock_offset_s: float = Field(
        default=0.0, description="Profiles, simulated profiler: its clock minus this host's, s."
    )

    @model_validator(mode="after")
    def _modes_need_their_settings(self) -> ScannerAdapterSettings:
        if self.scanner_mode == "replay" and self.scanner_replay_dir is None:
            raise ValueError("scanner_replay_dir: the replay scanner needs a folder of clouds")
        if self.scanner_mode == "export-folder" and self.scanner_export_dir is None:
            raise ValueError("scanner_export_dir: the export-folder scanner needs the vendor's export folder")
        return self
