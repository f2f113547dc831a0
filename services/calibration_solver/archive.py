"""A finished job's result kept in its archive folder, signed as published, to answer later queries.

``<archive>/<job_id>/result.json`` holds the result event's payload exactly as it was published,
``result.mac`` its signature (:mod:`services.bus.signing`). Both are written (atomically) before
the event is published, so a submitter that missed the event — a gateway frozen or restarted while
the job ended — reads the same signed result with a :class:`~schemas.jobs.QueryCalibration`
instead of running the job again.
"""

from __future__ import annotations

import os
from pathlib import Path

from services.bus.signing import Signed

RESULT = "result.json"
MAC = "result.mac"


def _write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def record_result(folder: Path, signed: Signed) -> None:
    """Keep ``signed`` (the result event's payload and signature) in the job's ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    _write(folder / MAC, (signed.mac or "").encode())
    _write(folder / RESULT, signed.payload)


def recorded_result(folder: Path) -> Signed | None:
    """The result kept in ``folder``, or None if the job has not finished there."""
    try:
        payload = (folder / RESULT).read_bytes()
        mac = (folder / MAC).read_text(encoding="ascii").strip()
    except (FileNotFoundError, UnicodeDecodeError):
        return None
    return Signed(payload, mac or None)
