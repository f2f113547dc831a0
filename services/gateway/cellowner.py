"""Who holds the cell: a calibration job and a blade registration both drive the robot, one at a time.

One :class:`CellOwner` is created in the gateway's lifespan and shared by the job engine and the
registration engine: each decides to start work only under :meth:`CellOwner.deciding`, after
:meth:`CellOwner.holder` said the cell is free, and tells :meth:`CellOwner.released` when its work
ended so that the other looks for work at once.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from sqlalchemy import select
from sqlalchemy.orm import Session

from services.gateway.db import CalibrationJob, Registration
from services.gateway.db.models import ACTIVE_STATUSES


class CellOwner:
    """The one place that knows whether the robot is taken, and by what."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._listeners: list[Callable[[], None]] = []

    @contextmanager
    def deciding(self) -> Iterator[None]:
        """Hold while deciding what drives the robot next (and recording it)."""
        with self._lock:
            yield

    @staticmethod
    def holder(s: Session) -> str | None:
        """What holds the cell now (a job the solver runs, a registration running), or None."""
        job = s.scalar(select(CalibrationJob.id).where(CalibrationJob.status.in_(ACTIVE_STATUSES)))
        if job is not None:
            return f"calibration job {job} is active"
        reg = s.scalar(select(Registration.id).where(Registration.status == "running"))
        return None if reg is None else f"registration {reg} is running"

    def on_release(self, listener: Callable[[], None]) -> None:
        """Call ``listener`` (it must not block) whenever the cell may have become free."""
        self._listeners.append(listener)

    def released(self) -> None:
        """Work on the cell ended: let every engine look for the next."""
        for listener in self._listeners:
            listener()
