"""The vendor-export scanner: the scanner's own software writes one cloud file per trigger.

Handshake, in one folder: for each scan the adapter writes a trigger file ``<n>.trigger``
(``n`` six digits, one more than any trigger or scan in the folder; JSON with the request id and,
when the robot adapter reports one, the robot pose the scan belongs to); the scanner side —
the vendor software, or the small watcher that fires its trigger input — answers with the scan
``<n>.<ext>`` (PLY, PCD, E57, NPY, CSV/XYZ/TXT, mm in {S}), written under another name and
renamed when complete. The adapter waits for it up to ``timeout`` s, reads it with
:func:`services.io.read_cloud`, and removes the trigger. A scan that does not come in time fails
the request with the folder and the trigger named; its trigger is withdrawn, so a late answer to
it is never taken for the next scan (the next trigger has a new number).
"""

from __future__ import annotations

import json
import os
import re
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from services.bus import Refused
from services.io import DocumentError
from services.io.pointclouds import CLOUD_SUFFIXES, read_cloud

_NUMBERED = re.compile(r"^(\d{6})\.")
_KINDS = "|".join(s[1:] for s in CLOUD_SUFFIXES)


class ExportFolderScanner:
    """Triggers scans by file and waits for the vendor's export, one at a time.

    Parameters
    ----------
    folder : the shared folder (it must exist).
    timeout : s to wait for the scan file after the trigger.
    poll : s between looks at the folder.
    """

    def __init__(self, folder: Path, timeout: float = 2.0, poll: float = 0.01) -> None:
        if not folder.is_dir():
            raise ValueError(f"scanner_export_dir: {folder} is not a folder")
        if not timeout > 0:
            raise ValueError(f"scanner_export_timeout_s: expected a positive time, got {timeout}")
        self.folder = folder
        self.timeout = timeout
        self.poll = poll
        self._lock = threading.Lock()
        used = [int(m.group(1)) for p in folder.iterdir() if (m := _NUMBERED.match(p.name))]
        self._next = max(used, default=0) + 1

    def _answer(self, n: int) -> Path | None:
        for suffix in CLOUD_SUFFIXES:
            path = self.folder / f"{n:06d}{suffix}"
            if path.is_file():
                return path
        return None

    def scan(self, request_id: str, pose: dict[str, Any] | None = None) -> tuple[np.ndarray, str]:
        """Trigger, wait, read: the cloud ``(M, 3)`` float32 mm in {S} and its file name.

        Raises
        ------
        Refused
            No file within the timeout, or a file :func:`read_cloud` refuses (its problem named).
        """
        with self._lock:
            n = self._next
            self._next += 1
            trigger = self.folder / f"{n:06d}.trigger"
            partial = self.folder / f".{n:06d}.trigger.part"
            partial.write_text(
                json.dumps({"trigger": n, "request_id": request_id, "pose": pose}), encoding="utf-8"
            )
            os.replace(partial, trigger)
            deadline = time.monotonic() + self.timeout
            try:
                while (path := self._answer(n)) is None:
                    if time.monotonic() >= deadline:
                        raise Refused(
                            f"export-folder: no scan file {n:06d}.<{_KINDS}> "
                            f"in {self.folder} within {self.timeout:.1f} s of trigger {n:06d} "
                            f"(request {request_id}): is the scanner software exporting there?"
                        )
                    time.sleep(self.poll)
            finally:
                trigger.unlink(missing_ok=True)
        try:
            points = read_cloud(path)
        except DocumentError as exc:
            raise Refused(f"export-folder: trigger {n:06d}: {exc}") from exc
        return np.asarray(points, dtype=np.float32), path.name
