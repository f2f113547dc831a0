"""CPU-heavy work of requests (parsing an upload, a comparison, a report) off the event loop.

Such work runs in worker threads (:meth:`Offload.run`), or, where it is pure Python that would
hold the GIL for seconds — parsing an upload — in worker processes (:meth:`Offload.run_process`):
a thread alone still took the GIL from the event loop for up to 0.3 s at a time while a 2 MiB
path CSV was parsed (and for the readers' first import). At most
:attr:`GatewaySettings.gateway_cpu_workers` run at once in each (an :class:`anyio.CapacityLimiter`;
further requests wait their turn without holding a thread), so the event loop keeps answering —
``/healthz``, polls, the 401s of the guards — while a 64 MiB path is parsed. The log context
(correlation id) travels into a thread, not into a process.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import anyio
import anyio.to_process
import anyio.to_thread

T = TypeVar("T")


class Offload:
    """A bounded pool of turns for CPU-heavy request work; created in the app's lifespan (on its
    event loop)."""

    def __init__(self, workers: int) -> None:
        self.limiter = anyio.CapacityLimiter(workers)
        self.processes = anyio.CapacityLimiter(workers)

    async def run(self, work: Callable[[], T]) -> T:
        """``work()`` in a worker thread once a turn is free; its result (or its exception)."""
        return await anyio.to_thread.run_sync(work, limiter=self.limiter)

    async def warm(self, prepare: Callable[[], object]) -> None:
        """Start every worker process and run ``prepare`` (a module-level function: the imports
        its work needs) in each — started from the lifespan, in the background, so that neither
        the fork of a worker from the event loop nor its first imports happen while requests
        are answered."""
        async with anyio.create_task_group() as group:
            for _ in range(int(self.processes.total_tokens)):
                group.start_soon(self.run_process, prepare)

    async def run_process(self, work: Callable[..., T], *args: object) -> T:
        """``work(*args)`` in a worker process once a turn is free (``work`` a module-level
        function; arguments and result pickled); its result (or its exception)."""
        return await anyio.to_process.run_sync(work, *args, limiter=self.processes)
