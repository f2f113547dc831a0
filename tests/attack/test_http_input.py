"""Bad input of each kind the trust issue found on the running gateway: every one a 4xx naming
the field, none a 5xx; the one 500 left (an unexpected exception) carries a generic detail and
an error id that is in the log, and the keep-alive connection it came on still works."""

from __future__ import annotations

import base64
import io
import json
import struct

import numpy as np
import pytest
from conftest import AttackTally
from http_served import ROBOT_STATE, SECRET, Served, request, send_json

from services.io.blade_files import PATH_COLUMNS

# The attack suite runs alone (see tests/attack/conftest.py).
pytestmark = pytest.mark.serial

JOB = {"job_order": "WO-1", "equipment": "CELL-03"}
REG = {**JOB, "calibration": "cell1:v1"}


def _cursor(text: str) -> str:
    return base64.urlsafe_b64encode(text.encode()).decode().rstrip("=")


def _path_csv(strip: str) -> bytes:
    row = ["0", "0", "0", "0", "0", "1", "1", "0", "0", "20", strip, "1"]
    return (",".join(PATH_COLUMNS) + "\n" + ",".join(row) + "\n").encode()


def _npz(**arrays: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


_PLY = (
    b"ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\nproperty float x\n"
    b"property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
    b"end_header\n"
)

#: (what, method, path, body, content type, expected status, text the answer must name).
JSON_CASES: list[tuple[str, str, str, object, int, str]] = [
    ("plan below the planner's minimum", "POST", "/v1/calibration-jobs", {**JOB, "plan": 10}, 422, "plan"),
    ("plan as a string", "POST", "/v1/calibration-jobs", {**JOB, "plan": "12"}, 422, "plan"),
    ("poses of 1e6 rad", "POST", "/v1/calibration-jobs", {**JOB, "poses": [[1e6] * 6] * 12}, 422, "poses"),
    (
        "settle as a string",
        "POST",
        "/v1/calibration-jobs",
        {**JOB, "plan": 13, "settle_s": "1"},
        422,
        "settle_s",
    ),
    ("force as 'yes'", "POST", "/v1/calibrations/cell1:v1/activate", {"force": "yes"}, 422, "force"),
    ("force as 1", "POST", "/v1/calibrations/cell1:v1/activate", {"force": 1}, 422, "force"),
    ("blade path", "POST", "/v1/blade-registrations", {**REG, "blade": "../../etc/passwd"}, 422, "blade"),
    (
        "raster spacing 1e-300",
        "POST",
        "/v1/blade-registrations",
        {**REG, "blade": "nuclear-900", "raster": {"strips_per_side": 8, "spacing": 1e-300}},
        422,
        "waypoints",
    ),
    (
        "raster spacing 5e-324",
        "POST",
        "/v1/blade-registrations",
        {**REG, "blade": "nuclear-900", "raster": {"spacing": 5e-324}},
        422,
        "waypoints",
    ),
    (
        "raster spacing 0.001",
        "POST",
        "/v1/blade-registrations",
        {**REG, "blade": "nuclear-900", "raster": {"spacing": 0.001}},
        422,
        "waypoints",
    ),
    ("an unknown field", "POST", "/v1/calibration-jobs", {**JOB, "plan": 13, "robot": "x"}, 422, "robot"),
    ("a bare number", "POST", "/v1/calibration-jobs", 12, 422, "body"),
]

#: (what, path, body, media type, expected status, text the answer must name).
_PLY_2E9 = _PLY + bytes(246 - len(_PLY))
_STL_4E9 = bytes(80) + struct.pack("<I", 4_000_000_000) + bytes(50)
_LONG_FIELD = (",".join(PATH_COLUMNS) + '\n"' + "1" * 200_000 + '"' + ",0" * 11 + "\n").encode()
_NO_JOINTS = _npz(points_S=np.zeros((4, 3), np.float32), pose_index=np.zeros(4, np.int64), q=np.zeros((2, 0)))
PLY, STL, CSV, NPZ = (
    "application/vnd.grindcell.ply",
    "model/stl",
    "text/csv",
    "application/vnd.grindcell.blade-scan+npz",
)
DATASETS = "/v1/calibration-datasets?name=d&robot=abb-irb6650s"

#: (what, path, body, media type, expected status, text the answer must name).
UPLOAD_CASES: list[tuple[str, str, bytes, str, int, str]] = [
    ("PLY of 2e9 vertices", "/v1/blade-models?name=ply", _PLY_2E9, PLY, 422, "element vertex 2000000000"),
    ("STL of 4e9 triangles", "/v1/blade-models?name=stl", _STL_4E9, STL, 422, "triangle count"),
    (
        "CSV field of 200,000 chars",
        "/v1/paths?name=field",
        _LONG_FIELD,
        CSV,
        422,
        "field larger than field limit",
    ),
    ("strip of 1e300", "/v1/paths?name=huge", _path_csv("1e300"), CSV, 422, "strip"),
    ("strip of NaN", "/v1/paths?name=nan", _path_csv("nan"), CSV, 422, "strip"),
    ("scan with 0 joints", "/v1/blade-scans?name=s0", _NO_JOINTS, NPZ, 422, "q: expected"),
    ("garbage CSV", DATASETS, b"\xff\xfe\x00garbage", CSV, 422, ""),
]

GET_CASES: list[tuple[str, str, int, str]] = [
    ("cursor of 24 nines", "/v1/calibration-jobs?cursor=" + _cursor("seq:" + "9" * 24), 422, "cursor"),
    ("cursor past BIGINT", "/v1/calibration-jobs?cursor=" + _cursor(f"seq:{2**63}"), 422, "cursor"),
    (
        "cursor of registrations",
        "/v1/blade-registrations?cursor=" + _cursor("seq:" + "9" * 24),
        422,
        "cursor",
    ),
    ("compare of 2000 poses", "/v1/calibrations/cell1:v1/compare?other=cell1:v2&poses=2000", 422, "poses"),
    ("calibration id of 10 digits", "/v1/calibrations/cell1:v1234567890", 404, "calibration"),
]


def _check(status: int, text: str, expected: int, named: str) -> bool:
    return status == expected and named.lower() in text.lower()


def test_bad_json_bodies_are_refused_naming_the_field(gateway: Served, attack_tally: AttackTally) -> None:
    conn = gateway.connection()
    wrong = []
    for what, method, path, body, expected, named in JSON_CASES:
        status, doc = send_json(conn, method, path, body, gateway.headers())
        if not _check(status, json.dumps(doc), expected, named):
            wrong.append((what, status, doc.get("detail")))
        attack_tally.tried(1, server_errors=int(status >= 500))
    assert not wrong, wrong


def test_bad_uploads_are_refused_naming_the_field(gateway: Served, attack_tally: AttackTally) -> None:
    conn = gateway.connection()
    wrong = []
    for what, path, body, media, expected, named in UPLOAD_CASES:
        status, _, data = request(conn, "POST", path, body, gateway.headers(**{"Content-Type": media}))
        if not _check(status, data.decode(errors="replace"), expected, named):
            wrong.append((what, status, data[:300]))
        attack_tally.tried(1, server_errors=int(status >= 500))
    assert not wrong, wrong
    _, _, listed = request(conn, "GET", "/v1/paths", headers=gateway.headers("read"))
    assert json.loads(listed)["items"] == [], "a refused upload stores nothing"


def test_bad_queries_are_refused(gateway: Served, attack_tally: AttackTally) -> None:
    conn = gateway.connection()
    wrong = []
    for what, path, expected, named in GET_CASES:
        status, _, data = request(conn, "GET", path, headers=gateway.headers("read"))
        if not _check(status, data.decode(), expected, named):
            wrong.append((what, status, data[:300]))
        attack_tally.tried(1, server_errors=int(status >= 500))
    assert not wrong, wrong


def test_a_500_is_generic_has_an_error_id_in_the_log_and_keeps_the_connection(
    gateway: Served, attack_tally: AttackTally
) -> None:
    conn = gateway.connection()
    status, headers, data = request(conn, "GET", ROBOT_STATE, headers=gateway.headers("read"))
    assert status == 500 and headers["content-type"].startswith("application/problem+json")
    doc = json.loads(data)
    assert SECRET not in data.decode() and "RuntimeError" not in data.decode()
    assert doc["error_id"] in doc["detail"] and doc["error_id"].startswith("err-")
    assert headers.get("connection", "keep-alive") != "close"
    # The next request on the same connection is answered.
    again, _, body = request(conn, "GET", "/v1/calibration-jobs", headers=gateway.headers("read"))
    assert again == 200 and json.loads(body)["items"] == []
    records = [json.loads(line) for line in gateway.log.read_text().splitlines() if line.startswith("{")]
    logged = [r for r in records if doc["error_id"] in r.get("message", "")]
    assert len(logged) == 1 and SECRET in logged[0]["exc"]
    attack_tally.tried(2)
