"""Uploads: validated before anything is stored; oversized, wrong-type or malformed → clear 4xx."""

from __future__ import annotations

import io
import json

import numpy as np
from conftest import Gateway

CSV = "text/csv"


def _stored(gw: Gateway) -> list[str]:
    blobs = gw.settings.gateway_data_dir / "blobs"
    return sorted(p.name for p in blobs.rglob("*") if p.is_file()) if blobs.exists() else []


def _npy(points: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, points, allow_pickle=False)
    return buf.getvalue()


def test_blade_model_upload_list_get_download(gateway: Gateway) -> None:
    data = _npy(np.random.default_rng(0).normal(size=(500, 3)) * 50)
    h = gateway.headers(**{"Content-Type": "application/vnd.grindcell.npy"})
    r = gateway.client.post("/v1/blade-models", params={"name": "blade-A"}, content=data, headers=h)
    assert r.status_code == 201, r.text
    art = r.json()
    assert art["summary"]["points"] == 500 and r.headers["Location"] == art["href"]
    again = gateway.client.post("/v1/blade-models", params={"name": "blade-A"}, content=data, headers=h)
    assert again.status_code == 200 and again.json()["id"] == art["id"]
    other = _npy(np.ones((10, 3)))
    clash = gateway.client.post("/v1/blade-models", params={"name": "blade-A"}, content=other, headers=h)
    assert clash.status_code == 409
    listed = gateway.client.get("/v1/blade-models", headers=gateway.headers("read")).json()["items"]
    assert [a["name"] for a in listed] == ["blade-A"]
    got = gateway.client.get(f"{art['href']}/content", headers=gateway.headers("read"))
    assert got.content == data


def test_bad_uploads_are_refused_and_store_nothing(gateway: Gateway) -> None:
    url = "/v1/blade-models"
    cases = [
        (b"1,2,3\n" * 50_000, CSV, 413),  # over the 200 kB test limit
        (b"x,y,z\nnot,a,number\n", CSV, 422),  # malformed
        (b"\x89PNG....", "image/png", 415),  # wrong type
        (b"", CSV, 422),  # empty
        (b"1,2,nan\n", CSV, 422),  # non-finite
    ]
    for body, media, status in cases:
        h = gateway.headers(**{"Content-Type": media})
        r = gateway.client.post(url, params={"name": "b"}, content=body, headers=h)
        assert r.status_code == status, (media, r.text)
        assert r.headers["content-type"] == "application/problem+json" and r.json()["detail"]
    bad_name = gateway.client.post(
        url, params={"name": "../x"}, content=b"1,2,3\n", headers=gateway.headers(**{"Content-Type": CSV})
    )
    assert bad_name.status_code == 422
    assert _stored(gateway) == []
    assert gateway.client.get(url, headers=gateway.headers("read")).json()["items"] == []


def test_path_upload_validates_frames(gateway: Gateway) -> None:
    good = {"blade": "blade-A", "T_W_P": [np.eye(4).tolist(), np.eye(4).tolist()]}
    h = gateway.headers(**{"Content-Type": "application/json"})
    r = gateway.client.post("/v1/paths", params={"name": "p1"}, content=json.dumps(good), headers=h)
    assert r.status_code == 201 and r.json()["summary"]["frames"] == 2
    skew = np.eye(4)
    skew[0, 1] = 0.5
    for body, fragment in (
        ({**good, "T_W_P": [skew.tolist()]}, "orthonormal"),
        ({**good, "extra": 1}, "extra"),
        ({"blade": "b", "T_W_P": [[[1, 0, 0], [0, 1, 0]]]}, "T_W_P"),
    ):
        bad = gateway.client.post("/v1/paths", params={"name": "p2"}, content=json.dumps(body), headers=h)
        assert bad.status_code == 422 and fragment.lower() in bad.json()["detail"].lower(), bad.text
    not_json = gateway.client.post("/v1/paths", params={"name": "p2"}, content=b"{", headers=h)
    assert not_json.status_code == 422
    wrong = gateway.client.post(
        "/v1/paths",
        params={"name": "p2"},
        content=b"x",
        headers=gateway.headers(**{"Content-Type": "text/plain"}),
    )
    assert wrong.status_code == 415
    assert len(_stored(gateway)) == 1
