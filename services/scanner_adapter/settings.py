"""Scanner-adapter settings (environment, prefix ``GRINDCELL_``)."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, PositiveFloat, model_validator

from services.bus import BusSettings


class ScannerAdapterSettings(BusSettings):
    """The bus, and which scanner: simulated (the seed's cell) or a folder replayed file by file."""

    scanner_mode: Literal["simulated", "replay"] = "simulated"
    scanner_replay_dir: Path | None = Field(
        default=None, description="Folder of .ply/.pcd/.npy clouds (mm, {S}), one per request, by name."
    )
    scanner_pitch_scale: PositiveFloat = Field(
        default=1.0, description="Simulated: default lateral pitch multiplier (requests may override)."
    )
    scanner_seed: int = Field(default=0, description="Seeds the simulated scanner's noise.")

    @model_validator(mode="after")
    def _replay_needs_a_folder(self) -> ScannerAdapterSettings:
        if self.scanner_mode == "replay" and self.scanner_replay_dir is None:
            raise ValueError("scanner_replay_dir: the replay scanner needs a folder of clouds")
        return self
