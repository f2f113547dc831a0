"""The wire format: JSON messages, binary frames with checked arrays, clear refusals."""

from __future__ import annotations

import json
from datetime import UTC, datetime

import numpy as np
import pytest

from schemas.scan import ScanReply, ScanRequest
from services.bus import CodecError, decode, encode
from services.bus.codec import MAGIC, Scratch, encode_into
from services.bus.settings import BusSettings


def _reply() -> ScanReply:
    return ScanReply(request_id="r1", source="test", acquired=datetime.now(UTC))


def test_small_messages_travel_as_json() -> None:
    payload = encode(ScanRequest(request_id="r1", pitch_scale=2.0))
    assert json.loads(payload)["schema_id"] == "grindcell.scan-request/1"
    assert decode(payload, (ScanRequest,)).message.pitch_scale == 2.0


def test_arrays_round_trip_bit_identical() -> None:
    rng = np.random.default_rng(0)
    points = rng.normal(size=(1001, 3)).astype(np.float32)
    poses = np.tile(np.eye(4), (3, 1, 1))
    payload = encode(_reply(), {"points": points, "T": poses})
    assert payload[:4] == MAGIC
    frame = decode(payload, (ScanReply,))
    assert frame.message.request_id == "r1"
    assert frame.arrays["points"].dtype == np.dtype("<f4")
    assert frame.arrays["points"].tobytes() == points.tobytes()
    np.testing.assert_array_equal(frame.arrays["T"], poses)
    assert not frame.arrays["points"].flags.writeable


def test_an_empty_cloud_is_a_valid_frame() -> None:
    frame = decode(encode(_reply(), {"points": np.empty((0, 3), np.float32)}), (ScanReply,))
    assert frame.arrays["points"].shape == (0, 3)


def test_big_endian_and_strided_input_are_sent_little_endian_c_order() -> None:
    a = np.arange(12, dtype=">f4").reshape(4, 3)[::2]
    out = decode(encode(_reply(), {"points": a}), (ScanReply,)).arrays["points"]
    np.testing.assert_array_equal(out, a)
    assert out.dtype.str == "<f4"


def test_a_flipped_byte_fails_the_checksum() -> None:
    payload = bytearray(encode(_reply(), {"points": np.ones((100, 3), np.float32)}))
    payload[-5] ^= 0x01
    with pytest.raises(CodecError, match="xxh3-128 checksum mismatch"):
        decode(payload, (ScanReply,))


def test_truncated_and_padded_frames_are_refused() -> None:
    payload = encode(_reply(), {"points": np.ones((100, 3), np.float32)})
    with pytest.raises(CodecError, match="ends 12 bytes early"):
        decode(payload[:-12], (ScanReply,))
    with pytest.raises(CodecError, match="after the last array"):
        decode(payload + b"\0\0", (ScanReply,))


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        (b"\x00\x01garbage", "neither a JSON message"),
        (b'{"schema_id": "grindcell.scan-request/2", "request_id": "r"}', "expected one of"),
        (b'{"request_id": "r"}', "got None"),
        (b'{"schema_id": "grindcell.scan-request/1", "request_id": ""}', "request_id"),
        (b"[1, 2]", "expected one of"),
    ],
)
def test_malformed_and_wrong_version_messages_are_refused(payload: bytes, match: str) -> None:
    with pytest.raises(CodecError, match=match):
        decode(payload, (ScanRequest,))


@pytest.mark.parametrize("old", [b"grindcell.frame/1", b"grindcell.frame/9"])
def test_a_frame_of_another_version_is_refused(old: bytes) -> None:
    payload = encode(_reply(), {"points": np.ones((2, 3), np.float32)}).replace(b"grindcell.frame/2", old)
    with pytest.raises(CodecError, match=r"expected version 'grindcell.frame/2', got 'grindcell.frame/"):
        decode(payload, (ScanReply,))


def test_the_header_names_the_checksum_and_an_unknown_one_is_refused() -> None:
    payload = encode(_reply(), {"points": np.ones((2, 3), np.float32)})
    assert b'"checksum":"xxh3-128"' in payload
    with pytest.raises(CodecError, match="unknown checksum algorithm 'sha2-256'"):
        decode(payload.replace(b'"checksum":"xxh3-128"', b'"checksum":"sha2-256"'), (ScanReply,))


def test_int64_arrays_travel_and_other_integers_are_not_sent() -> None:
    index = np.arange(7, dtype=np.int64)
    out = decode(encode(_reply(), {"pose_index": index}), (ScanReply,)).arrays["pose_index"]
    np.testing.assert_array_equal(out, index)
    assert out.dtype.str == "<i8"
    with pytest.raises(ValueError, match="float32, float64 or int64"):
        encode(_reply(), {"points": np.ones((2, 3), np.int32)})


def test_shared_memory_pool_is_sized_from_the_largest_cloud() -> None:
    s = BusSettings(max_cloud_points=2_000_000)
    assert s.shm_pool_bytes >= 2 * 24_000_000
    assert s.shm_pool_bytes % (1 << 20) == 0


def _arrays_for(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(n)
    return {"points": rng.normal(size=(n, 3)).astype(np.float32), "T": np.tile(np.eye(4), (2, 1, 1))}


def test_encode_into_writes_the_bytes_of_encode_reusing_one_buffer() -> None:
    message = ScanReply(request_id="r1", source="test", acquired=datetime(2024, 1, 2, tzinfo=UTC))
    scratch = Scratch()
    big = encode_into(message, _arrays_for(2000), scratch)
    capacity = scratch.capacity
    assert capacity >= len(big)
    for n in (1200, 2000, 5, 0, 1900):  # shrink a little, back, much smaller, nearly back
        frame = encode_into(message, _arrays_for(n), scratch)
        assert bytes(frame) == encode(message, _arrays_for(n)), n
        assert (frame is big) == (n > 1000), n  # small frames do not shrink the reused buffer
        assert scratch.capacity == capacity, n
    decoded = decode(encode_into(message, _arrays_for(1500), scratch), (ScanReply,))
    assert decoded.arrays["points"].tobytes() == _arrays_for(1500)["points"].tobytes()


def test_encode_into_converts_like_encode() -> None:
    strided_big_endian = np.arange(30, dtype=">f8").reshape(10, 3)[::3]
    frame = encode_into(_reply(), {"points": strided_big_endian}, Scratch())
    out = decode(frame, (ScanReply,)).arrays["points"]
    np.testing.assert_array_equal(out, strided_big_endian)
    assert out.dtype.str == "<f8"


def test_a_scratch_still_viewed_is_replaced_not_resized() -> None:
    scratch = Scratch()
    first = encode_into(_reply(), _arrays_for(100), scratch)
    view = decode(first, (ScanReply,)).arrays["points"]  # keeps a buffer export on ``first``
    second = encode_into(_reply(), _arrays_for(90), scratch)
    assert second is not first
    np.testing.assert_array_equal(view, _arrays_for(100)["points"])  # the old frame is intact


def test_a_flipped_byte_in_a_scratch_frame_fails_the_checksum() -> None:
    frame = encode_into(_reply(), {"points": np.ones((100, 3), np.float32)}, Scratch())
    frame[-5] ^= 0x01
    with pytest.raises(CodecError, match="xxh3-128 checksum mismatch"):
        decode(frame, (ScanReply,))
