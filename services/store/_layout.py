"""Where the lifecycle store keeps its files, and how they are named.

::

    <data dir>/cells/<cell_id>/calibrations/<version:04d>-<sha12>.json   immutable results
    <data dir>/cells/<cell_id>/activations/<sequence:04d>.json          immutable activations
    <data dir>/cells/<cell_id>/active.json                              the latest activation
"""

from __future__ import annotations

import fcntl
import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from schemas.store import CELL_ID_PATTERN

#: Environment variable naming the data directory; ``--store DIR`` overrides it.
DATA_DIR_ENV = "GRINDCELL_DATA_DIR"
#: The data directory when neither is given (relative to the working directory).
DEFAULT_DATA_DIR = Path("grindcell-data")

_CALIBRATION_FILE = re.compile(r"^(\d{4,})-([0-9a-f]{12})\.json$")


def data_dir(explicit: Path | None = None) -> Path:
    """The store's data directory: ``explicit``, else ``$GRINDCELL_DATA_DIR``, else the default."""
    if explicit is not None:
        return explicit
    env = os.environ.get(DATA_DIR_ENV)
    return Path(env) if env else DEFAULT_DATA_DIR


def check_cell_id(cell_id: str) -> str:
    """Return ``cell_id`` if it is a safe directory name (:data:`CELL_ID_PATTERN`), else raise."""
    if not re.fullmatch(CELL_ID_PATTERN, cell_id):
        raise ValueError(
            f"cell: {cell_id!r} is not a cell id (letters, digits, '.', '_', '-'; up to 64, "
            "starting with a letter or digit)"
        )
    return cell_id


@dataclass(frozen=True)
class StoredFile:
    """A calibration file of the store, as its name describes it."""

    version: int
    sha12: str
    path: Path


@dataclass(frozen=True)
class CellLayout:
    """The paths of one cell under a data directory."""

    root: Path
    cell_id: str

    @property
    def directory(self) -> Path:
        return self.root / "cells" / self.cell_id

    @property
    def calibrations(self) -> Path:
        return self.directory / "calibrations"

    @property
    def activations(self) -> Path:
        return self.directory / "activations"

    @property
    def active(self) -> Path:
        return self.directory / "active.json"

    def calibration_path(self, version: int, sha256: str) -> Path:
        """The file of calibration ``version`` whose content digest is ``sha256``."""
        return self.calibrations / f"{version:04d}-{sha256[:12]}.json"

    def activation_path(self, sequence: int) -> Path:
        return self.activations / f"{sequence:04d}.json"

    def stored_files(self) -> list[StoredFile]:
        """The calibration files, by version (other names, e.g. temporaries, are ignored)."""
        if not self.calibrations.is_dir():
            return []
        found = []
        for p in self.calibrations.iterdir():
            m = _CALIBRATION_FILE.match(p.name)
            if m:
                found.append(StoredFile(int(m.group(1)), m.group(2), p))
        return sorted(found, key=lambda f: f.version)

    def activation_files(self) -> list[Path]:
        """The activation records, in sequence."""
        if not self.activations.is_dir():
            return []
        return sorted(p for p in self.activations.glob("[0-9]*.json"))

    @contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the cell's exclusive lock (another ``grindcell`` adding or activating waits)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        with open(self.directory / ".lock", "a") as fh:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def cell_ids(root: Path) -> list[str]:
    """The cells of the data directory ``root``, sorted."""
    cells = root / "cells"
    if not cells.is_dir():
        return []
    return sorted(p.name for p in cells.iterdir() if p.is_dir() and re.fullmatch(CELL_ID_PATTERN, p.name))
