"""The skeleton the gateway's engines share: one thread that does a step every interval or at once
when kicked, until stopped; a step that raises is logged and the loop goes on."""

from __future__ import annotations

import logging
import threading
from abc import ABC, abstractmethod

log = logging.getLogger(__name__)


class Worker(ABC):
    """A background loop around :meth:`step` (override it, and :meth:`wait_s` to poll faster).

    Parameters
    ----------
    name : the thread's name (and what a failed step is logged as).
    interval_s : seconds between steps when nobody kicks, s.
    join_s : how long :meth:`stop` waits for the step in flight, s.
    """

    def __init__(self, name: str, interval_s: float, join_s: float) -> None:
        self.name = name
        self.interval_s = interval_s
        self._join_s = join_s
        self._stop = threading.Event()
        self._kick = threading.Event()
        self._thread: threading.Thread | None = None

    @abstractmethod
    def step(self) -> None:
        """One round of work (the subclass's)."""

    def wait_s(self) -> float:
        """The pause before the next step unless kicked, s (default: the interval)."""
        return self.interval_s

    def start_loop(self) -> None:
        """Start the thread."""
        self._thread = threading.Thread(target=self._loop, name=self.name, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop after the step in flight (waiting up to ``join_s``)."""
        self._stop.set()
        self._kick.set()
        if self._thread is not None:
            self._thread.join(self._join_s)

    def kick(self) -> None:
        """Do the next step now instead of after the pause."""
        self._kick.set()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.step()
            except Exception:
                log.exception("%s: step failed", self.name)
            self._kick.wait(self.wait_s())
            self._kick.clear()
