"""The wire format of bus messages: JSON, or a binary frame when the message carries arrays.

A frame is ``MAGIC`` (4 bytes) · header length (uint32, little-endian) · header (UTF-8 JSON:
frame version, the checksum algorithm, the message, one :class:`~schemas.bus.ArrayHeader` per
array) · zero padding to a multiple of 8 · the arrays' raw C-order bytes, back to back. Point
clouds travel as (M, 3) little-endian float32, never as JSON lists; every array's checksum is
checked on decode.

The checksum is xxHash's XXH3-128 (``xxhash``): it catches a corrupted or mis-assembled payload
at memory speed (~25 GB/s here, where SHA-256 ran at ~1.5 GB/s and capped the bus below raw
Zenoh). It is not a security measure: the transport's TLS is. Content-addressed files elsewhere
(the store, dataset digests) stay SHA-256.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final, Generic, TypeVar

import numpy as np
import xxhash
from pydantic import ValidationError

from schemas.bus import ArrayHeader, BusMessage
from services.bus.errors import CodecError

MAGIC: Final = b"GCF1"
#: Frame layout version; /2 names the checksum algorithm (/1 carried SHA-256 per array).
FRAME_VERSION: Final = "grindcell.frame/2"
#: The per-array checksum of a frame, by the name the header gives it.
CHECKSUMS: Final = {"xxh3-128": xxhash.xxh3_128_hexdigest}
CHECKSUM: Final = "xxh3-128"
_PREFIX = struct.Struct("<4sI")
_ALIGN = 8

M = TypeVar("M", bound=BusMessage)


@dataclass(frozen=True, eq=False)
class Frame(Generic[M]):
    """A decoded message and its arrays (read-only views of the payload)."""

    message: M
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)


def _checked_array(name: str, array: np.ndarray) -> np.ndarray:
    a = np.asarray(array)
    if not (
        (a.dtype.kind == "f" and a.dtype.itemsize in (4, 8))
        or (a.dtype.kind == "i" and a.dtype.itemsize == 8)
    ):
        raise ValueError(f"arrays[{name!r}]: expected float32, float64 or int64, got {a.dtype}")
    return np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))


@dataclass(frozen=True, eq=False)
class _Layout:
    """A frame before it is written: prefix, header and padding, then the arrays' bytes."""

    head: bytes
    arrays: tuple[np.ndarray, ...]
    size: int


def _layout(message: BusMessage, arrays: Mapping[str, np.ndarray]) -> _Layout:
    """Check ``arrays``, checksum them in place (no copy of C-order little-endian input), build the header."""
    data = {name: _checked_array(name, a) for name, a in arrays.items()}
    digest = CHECKSUMS[CHECKSUM]
    heads = [
        ArrayHeader(name=name, dtype=a.dtype.str, shape=a.shape, checksum=digest(a))  # type: ignore[arg-type]
        for name, a in data.items()
    ]
    header = json.dumps(
        {
            "frame": FRAME_VERSION,
            "checksum": CHECKSUM,
            "message": message.model_dump(mode="json"),
            "arrays": [h.model_dump(mode="json") for h in heads],
        },
        separators=(",", ":"),
    ).encode()
    pad = -(_PREFIX.size + len(header)) % _ALIGN
    head = _PREFIX.pack(MAGIC, len(header)) + header + b"\0" * pad
    values = tuple(data.values())
    return _Layout(head, values, len(head) + sum(a.nbytes for a in values))


def encode(message: BusMessage, arrays: Mapping[str, np.ndarray] | None = None) -> bytes:
    """The payload of ``message``: its JSON, or a binary frame when ``arrays`` are given.

    ``arrays`` maps names to float32/float64/int64 arrays of any shape (a cloud: (M, 3) float32,
    mm). The bus itself sends frames with :func:`encode_into` (no new ``bytes`` per message).
    """
    if not arrays:
        return message.model_dump_json().encode()
    layout = _layout(message, arrays)
    return b"".join([layout.head, *(a.reshape(-1).view(np.uint8).data for a in layout.arrays)])


class Scratch:
    """A bytearray reused across frames of similar size: one per sending thread.

    :meth:`take` hands out a buffer of exactly the requested size, resized in place: a frame
    up to the buffer's capacity, and down to half of it, costs neither an allocation nor page
    faults (a fresh 24 MB block can cost 6,000 of them). A much smaller frame gets a fresh
    buffer, so that the large one stays warm. It keeps as many bytes as its largest frame.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()

    @property
    def capacity(self) -> int:
        """Bytes the reused buffer holds without reallocating."""
        return max(self._buffer.__alloc__() - 1, 0)

    def take(self, size: int) -> bytearray:
        """A buffer of ``size`` bytes (contents undefined), valid until the next call."""
        if size < self.capacity // 2:
            return bytearray(size)
        buffer = self._buffer
        try:
            if len(buffer) > size:
                del buffer[size:]
            elif len(buffer) < size:
                buffer.extend(bytes(size - len(buffer)))
        except BufferError:  # a view of the previous frame is still alive: leave it be
            buffer = self._buffer = bytearray(size)
        return buffer


def encode_into(message: BusMessage, arrays: Mapping[str, np.ndarray], scratch: Scratch) -> bytearray:
    """The frame of ``message`` and ``arrays`` (the bytes of :func:`encode`), written into ``scratch``.

    Header and arrays are written once, the arrays straight from their memory (their checksum
    is computed over that memory, without a copy). The result is valid until the next use of
    ``scratch``: send it, or copy it into a shared-memory buffer, before encoding again.
    """
    layout = _layout(message, arrays)
    buffer = scratch.take(layout.size)
    start = len(layout.head)
    buffer[:start] = layout.head
    for a in layout.arrays:
        if a.nbytes:
            np.frombuffer(buffer, np.uint8, a.nbytes, start)[:] = a.reshape(-1).view(np.uint8)
        start += a.nbytes
    return buffer


def _message(raw: Any, expected: Sequence[type[M]]) -> M:
    """Validate ``raw`` as whichever of ``expected`` its ``schema_id`` names."""
    ids = {cls.schema_id_value(): cls for cls in expected}
    sid = raw.get("schema_id") if isinstance(raw, dict) else None
    cls = ids.get(sid) if isinstance(sid, str) else None
    if cls is None:
        raise CodecError(f"schema_id: expected one of {sorted(ids)}, got {sid!r}")
    try:
        return cls.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "message"
        raise CodecError(f"{sid}: {where}: {first['msg']}") from None


def _arrays(body: memoryview, heads: list[ArrayHeader], algorithm: str) -> dict[str, np.ndarray]:
    digest = CHECKSUMS[algorithm]
    out: dict[str, np.ndarray] = {}
    offset = 0
    for h in heads:
        dtype = np.dtype(h.dtype)
        count = int(np.prod(h.shape, dtype=np.int64))
        end = offset + count * dtype.itemsize
        if end > len(body):
            raise CodecError(f"arrays[{h.name!r}]: frame ends {end - len(body)} bytes early")
        chunk = body[offset:end]
        if digest(chunk) != h.checksum:
            raise CodecError(f"arrays[{h.name!r}]: {algorithm} checksum mismatch, the payload was corrupted")
        out[h.name] = np.frombuffer(chunk, dtype=dtype).reshape(h.shape)
        offset = end
    if offset != len(body):
        raise CodecError(f"frame: {len(body) - offset} bytes after the last array")
    return out


def decode(payload: bytes | bytearray | memoryview, expected: Sequence[type[M]]) -> Frame[M]:
    """Decode a payload as one of the ``expected`` message classes.

    Raises
    ------
    CodecError
        Not JSON nor a frame, an unknown frame version or checksum algorithm, a ``schema_id``
        other than the expected ones (wrong version), a field that fails validation, or an array
        whose checksum or size disagrees with its header.
    """
    view = memoryview(payload).cast("B")
    if bytes(view[:4]) != MAGIC:
        try:
            raw = json.loads(bytes(view))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CodecError(f"payload: neither a JSON message nor a grindcell frame ({exc})") from None
        return Frame(_message(raw, expected))
    if len(view) < _PREFIX.size:
        raise CodecError("frame: truncated prefix")
    _, n = _PREFIX.unpack_from(view)
    start = _PREFIX.size + n
    try:
        head = json.loads(bytes(view[_PREFIX.size : start]))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CodecError(f"frame header: not JSON ({exc})") from None
    if not isinstance(head, dict) or head.get("frame") != FRAME_VERSION:
        got = head.get("frame") if isinstance(head, dict) else None
        raise CodecError(f"frame: expected version {FRAME_VERSION!r}, got {got!r}")
    algorithm = head.get("checksum")
    if algorithm not in CHECKSUMS:
        raise CodecError(
            f"frame: unknown checksum algorithm {algorithm!r}; expected one of {sorted(CHECKSUMS)}"
        )
    try:
        heads = [ArrayHeader.model_validate(h) for h in head.get("arrays", [])]
    except ValidationError as exc:
        raise CodecError(f"frame header: bad array header ({exc.errors()[0]['msg']})") from None
    message = _message(head.get("message"), expected)
    body = view[start + (-start % _ALIGN) :]
    return Frame(message, _arrays(body, heads, algorithm))
