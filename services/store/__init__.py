"""The calibration lifecycle store: file based, under a data directory (``$GRINDCELL_DATA_DIR``)."""

from services.store._layout import DATA_DIR_ENV, DEFAULT_DATA_DIR, CellLayout, data_dir
from services.store._store import (
    DEFAULT_CELL,
    Activated,
    Added,
    CalibrationStore,
    HistoryEntry,
    StoredCalibration,
)

__all__ = [
    "DATA_DIR_ENV",
    "DEFAULT_CELL",
    "DEFAULT_DATA_DIR",
    "Activated",
    "Added",
    "CalibrationStore",
    "CellLayout",
    "HistoryEntry",
    "StoredCalibration",
    "data_dir",
]
