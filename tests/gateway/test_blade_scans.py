"""Blade-scan uploads: .npz archives validated before anything is stored; bad ones get a clear 4xx."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import httpx
import numpy as np
import pytest
from gateway_helpers import Gateway

from services.io.blade_files import write_blade_scan

NPZ = "application/vnd.grindcell.blade-scan+npz"


def scan_bytes(tmp: Path, m: int = 300, k: int = 3, **override: np.ndarray) -> bytes:
    """A blade scan archive of ``m`` points over ``k`` poses (arrays replaced by ``override``)."""
    rng = np.random.default_rng(0)
    arrays: dict[str, np.ndarray] = {
        "points_S": rng.normal(0.0, 50.0, (m, 3)).astype(np.float32),
        "pose_index": np.arange(m, dtype=np.int64) % k,
        "q": rng.uniform(-1.0, 1.0, (k, 6)),
    }
    arrays |= override
    path = tmp / "scan.npz"
    if override:
        np.savez(path, **arrays)  # type: ignore[arg-type]
    else:
        write_blade_scan(path, arrays["points_S"], arrays["pose_index"], arrays["q"])
    return path.read_bytes()


def _post(gw: Gateway, body: bytes, media: str = NPZ, name: str = "scan-1") -> httpx.Response:
    headers = gw.headers(**{"Content-Type": media})
    return gw.client.post("/v1/blade-scans", params={"name": name}, content=body, headers=headers)


def _stored(gw: Gateway) -> list[Path]:
    blobs = gw.settings.gateway_data_dir / "blobs"
    return [p for p in blobs.rglob("*") if p.is_file()] if blobs.exists() else []


def test_scan_upload_list_get_download(gateway: Gateway, tmp_path: Path) -> None:
    data = scan_bytes(tmp_path)
    r = _post(gateway, data)
    assert r.status_code == 201, r.text
    art = r.json()
    assert art["kind"] == "blade-scan" and art["id"].startswith("s-") and r.headers["Location"] == art["href"]
    assert art["summary"]["points"] == 300 and art["summary"]["poses"] == 3 and art["summary"]["joints"] == 6
    again = _post(gateway, data)
    assert again.status_code == 200 and again.json()["id"] == art["id"]
    assert _post(gateway, scan_bytes(tmp_path, m=301)).status_code == 409  # same name, other content
    listed = gateway.client.get("/v1/blade-scans", headers=gateway.headers("read")).json()["items"]
    assert [a["id"] for a in listed] == [art["id"]]
    assert gateway.client.get(art["href"], headers=gateway.headers("read")).json() == art
    content = gateway.client.get(f"{art['href']}/content", headers=gateway.headers("read"))
    assert content.content == data and content.headers["content-type"] == NPZ
    assert len(_stored(gateway)) == 1


def _zip(**members: bytes) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, body in members.items():
            z.writestr(name, body)
    return buf.getvalue()


def _npy_header(shape: tuple[int, ...]) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": shape})
    return buf.getvalue()


@pytest.mark.parametrize(
    ("case", "status", "says"),
    [
        ("not-a-zip", 422, "npz"),
        ("missing-q", 422, "missing arrays"),
        ("nan", 422, "finite"),
        ("pose-out-of-range", 422, "pose_index"),
        ("int-points", 422, "floating-point"),
        ("object-array", 422, "npz"),
        ("bomb", 422, "expand"),
        ("lying-header", 422, "claims"),
        ("wrong-type", 415, "Content-Type"),
        ("too-large", 413, "limit"),
        ("empty", 422, "empty"),
    ],
)
def test_bad_scans_are_refused_and_store_nothing(
    gateway: Gateway, tmp_path: Path, case: str, status: int, says: str
) -> None:
    rng = np.random.default_rng(1)
    points = rng.normal(0.0, 1.0, (30, 3)).astype(np.float32)
    bodies = {
        "not-a-zip": lambda: b"PK\x03\x04 not really",
        "missing-q": lambda: _missing_q(tmp_path),
        "nan": lambda: scan_bytes(tmp_path, points_S=np.where(points > 1.0, np.nan, points)),
        "pose-out-of-range": lambda: scan_bytes(tmp_path, pose_index=np.full(300, 7)),
        "int-points": lambda: scan_bytes(tmp_path, points_S=np.ones((300, 3), dtype=np.int32)),
        "object-array": lambda: scan_bytes(tmp_path, q=np.array([[object()] * 6] * 3, dtype=object)),
        # 1.2 MB of zeros deflates to about 1 kB: far under the 200 kB test limit, over 4 x it unpacked.
        "bomb": lambda: _zip(**{"points_S.npy": _npy_header((50_000, 3)) + bytes(1_200_000)}),
        "lying-header": lambda: _zip(**{"points_S.npy": _npy_header((10**9, 3)) + bytes(240)}),
        "wrong-type": lambda: scan_bytes(tmp_path),
        "too-large": lambda: bytes(250_000),
        "empty": lambda: b"",
    }
    body = bodies[case]()
    r = _post(gateway, body, "application/octet-stream" if case == "wrong-type" else NPZ)
    assert r.status_code == status, (case, r.text)
    assert r.headers["content-type"] == "application/problem+json" and says in r.json()["detail"], r.json()
    assert _stored(gateway) == []
    assert gateway.client.get("/v1/blade-scans", headers=gateway.headers("read")).json()["items"] == []


def _missing_q(tmp: Path) -> bytes:
    path = tmp / "noq.npz"
    np.savez(path, points_S=np.ones((3, 3), np.float32), pose_index=np.zeros(3, np.int64))
    return path.read_bytes()
