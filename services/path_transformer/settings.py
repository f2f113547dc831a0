"""Path-transformer settings (environment, prefix ``GRINDCELL_``)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field, PositiveFloat, PositiveInt

from libcal.registration import RegistrationSettings
from services.cell.blades import BladeSettings
from services.workflows.blade import INLIER_DISTANCE


class PathTransformerSettings(BladeSettings):
    """The bus, the built-in blades' meshes, where calibrations and scans live, and timeouts.

    ``data_dir`` (``GRINDCELL_DATA_DIR``) is the lifecycle store the ``grindcell store`` commands
    use; the active calibration of a cell is read from it for every request that asks for it.
    """

    data_dir: Path | None = Field(
        default=None, description="Lifecycle store; null: the store's default (./grindcell-data)."
    )
    transformer_archive_dir: Path = Field(
        default=Path("grindcell-transforms"),
        description=(
            "Each scanner scan goes to <dir>/<request_id>/scan.npz (points_S, pose_index, q), its "
            "check views (if asked for) to check_scan.npz beside it."
        ),
    )
    transformer_model_spacing: PositiveFloat = Field(
        default=0.7, description="CAD surface sampling for registration, mm."
    )
    transformer_model_seed: int = Field(default=0, description="Seeds the CAD surface sampling.")
    transformer_threads: PositiveInt = Field(default=1, description="Threads small_gicp may use.")
    transformer_inlier_distance: PositiveFloat = Field(
        default=INLIER_DISTANCE,
        description=(
            "A scan point this close to the CAD surface is an inlier, mm; libcal's default "
            "(libcal.registration.RegistrationSettings), as the CLI's."
        ),
    )
    transformer_move_timeout_s: PositiveFloat = Field(default=60.0, description="Longest wait for a move, s.")
    transformer_scan_timeout_s: PositiveFloat = Field(default=20.0, description="Longest wait for a scan, s.")

    def registration(self) -> RegistrationSettings:
        """The registration knobs these settings give (libcal's defaults otherwise)."""
        return RegistrationSettings(
            inlier_distance=self.transformer_inlier_distance, num_threads=self.transformer_threads
        )
