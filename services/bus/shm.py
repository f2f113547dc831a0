"""Large frames without extra copies: a shared-memory pool sized for the largest cloud, and payloads.

:func:`frame_payload` is how the bus sends a message: JSON as ``bytes``; where the session has
a :class:`ShmPool`, a frame written once into the sending thread's
:class:`~services.bus.codec.Scratch` and copied into a shared-memory buffer that Zenoh hands to
a peer on the same host without further copies (and serialises as usual for any other peer).
When the pool cannot take it — a frame larger than the pool, or a pool still full of buffers
the receivers hold — the scratch buffer itself is the payload, which Zenoh copies at the call.
Without a pool (shared memory off, a Zenoh built without it, a session not opened by
:func:`services.bus.bus_session`) a frame is :func:`~services.bus.codec.encode`'s ``bytes``.
Every way, the receiver decodes the same bytes.

Why (a 2M-point cloud, 24 MB, on the 2-core test host; ``python bench/bus.py --breakdown``): a
new ``bytes`` per frame and Zenoh's copy of it into a new buffer of its own (``query.reply``:
17 ms, 5,860 page faults: a freshly mapped 24 MB block every time; glibc's malloc thresholds,
``MALLOC_MMAP_THRESHOLD_``/``MALLOC_TRIM_THRESHOLD_``, did not remove them) were most of the
33 ms a request took. Now the frame is written into the
warm scratch buffer (checksum, header, one copy of the arrays) and copied once into the pool,
with no page faults; the reply itself then costs 0.2 ms, and the request 11–17 ms.

The receiving side gets the payload as ``ZBytes``; this Zenoh exposes no buffer view of it, so
``to_bytes()`` is the one copy, and :func:`~services.bus.codec.decode` views that copy.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any, Final

import numpy as np
import zenoh

from schemas.bus import BusMessage
from services.bus.codec import Scratch, encode, encode_into

log = logging.getLogger(__name__)

#: Frames smaller than this are not worth a shared-memory buffer.
SHM_MIN_BYTES: Final = 64 * 1024

Payload = bytes | bytearray | zenoh.ZBytes


class ShmPool:
    """A shared-memory segment of ``size_bytes`` from which frames are allocated.

    A buffer is taken back once every receiver has dropped it; an allocation that finds no
    room collects those (and defragments) before giving up, and then :meth:`payload` returns
    ``None``: the caller sends without shared memory. Keep the pool as long as its buffers may
    be in flight (a receiver cannot read a buffer whose pool is gone):
    :func:`services.bus.bus_session` keeps one per session, for the session's life.
    """

    def __init__(self, size_bytes: int) -> None:
        from zenoh import shm  # ModuleNotFoundError: zenoh built without shared memory

        self.size_bytes = size_bytes
        self._provider = shm.ShmProvider.default_backend(size_bytes)
        self._policy = shm.GarbageCollect(
            shm.Defragment(shm.JustAlloc(), shm.JustAlloc()), shm.Defragment(shm.JustAlloc(), shm.JustAlloc())
        )
        self._oversize_logged = False

    @classmethod
    def create(cls, size_bytes: int) -> ShmPool | None:
        """A pool, or ``None`` (logged) where this Zenoh or host cannot make one."""
        try:
            return cls(size_bytes)
        except (ImportError, zenoh.ZError) as exc:
            log.warning("no shared-memory pool (%s); frames go without it", exc)
            return None

    def payload(self, frame: bytes | bytearray) -> zenoh.ZBytes | None:
        """``frame`` copied into a shared-memory buffer, or ``None`` if the pool has no room."""
        size = len(frame)
        if size > self.size_bytes:
            if not self._oversize_logged:
                log.warning(
                    "a %d-byte frame exceeds the %d-byte shared-memory pool; such frames go without it "
                    "(raise max_cloud_points)",
                    size,
                    self.size_bytes,
                )
                self._oversize_logged = True
            return None
        try:
            buffer = self._provider.alloc(size, self._policy)
        except zenoh.ZError as exc:
            log.debug("shared-memory pool full for a %d-byte frame (%s); sending without it", size, exc)
            return None
        buffer[0:size] = frame
        return zenoh.ZBytes(buffer)


_local = threading.local()


def _scratch() -> Scratch:
    scratch: Scratch | None = getattr(_local, "scratch", None)
    if scratch is None:
        scratch = _local.scratch = Scratch()
    return scratch


def frame_payload(
    message: BusMessage, arrays: Mapping[str, np.ndarray] | None, pool: ShmPool | None = None
) -> Payload:
    """What to hand Zenoh for ``message``: JSON, a frame in shared memory, or the frame's bytes.

    Only with a ``pool`` and arrays of at least :data:`SHM_MIN_BYTES` is the frame written into
    the thread's scratch buffer (and, if the pool has room, copied into shared memory); if it
    stays there it is valid only until this thread encodes again: hand it to Zenoh (which
    copies it at the call) straight away. Without a pool the frame is :func:`encode`'s
    ``bytes``, as before: no buffer kept per thread where shared memory is off.
    """
    if not arrays:
        return encode(message)
    if pool is None or sum(np.asarray(a).nbytes for a in arrays.values()) < SHM_MIN_BYTES:
        return encode(message, arrays)
    frame = encode_into(message, arrays, _scratch())
    shared = pool.payload(frame)
    return frame if shared is None else shared


_pools: dict[int, tuple[zenoh.Session, ShmPool]] = {}
_pools_lock = threading.Lock()


def pool_of(session: Any) -> ShmPool | None:
    """The pool :func:`services.bus.bus_session` made for ``session``, if any."""
    entry = _pools.get(id(session))
    return entry[1] if entry is not None and entry[0] is session else None


@contextmanager
def attached(session: zenoh.Session, pool: ShmPool | None) -> Iterator[None]:
    """Make ``pool`` the pool of ``session`` while the block runs."""
    if pool is None:
        yield
        return
    with _pools_lock:
        _pools[id(session)] = (session, pool)
    try:
        yield
    finally:
        with _pools_lock:
            _pools.pop(id(session), None)
