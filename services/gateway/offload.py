"""CPU-heavy work of requests (parsing an upload, a comparison, a report) off the event loop.

Such work runs in worker threads, at most :attr:`GatewaySettings.gateway_cpu_workers` at once
(an :class:`anyio.CapacityLimiter`; further requests wait their turn without holding a thread),
so the event loop keeps answering — ``/healthz``, polls, the 401s of the guards — while a 64 MiB
path is parsed. The log context (correlation id) travels into the thread.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import anyio
import anyio.to_thread

T = TypeVar("T")


class Offload:
    """A bounded pool of turns for CPU-heavy request work; created in the app's lifespan (on its
    event loop)."""

    def __init__(self, workers: int) -> None:
        self.limiter = anyio.CapacityLimiter(workers)

    async def run(self, work: Callable[[], T]) -> T:
        """``work()`` in a worker thread once a turn is free; its result (or its exception)."""
        return await anyio.to_thread.run_sync(work, limiter=self.limiter)
