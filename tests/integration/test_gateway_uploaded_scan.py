"""A blade registration from an uploaded scan, over the real processes: the MES uploads a scan taken
earlier (here: the path transformer's own archive of a scan-now registration) and registers it
without the robot or scanner moving."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from test_gateway import _poses, _ready, gateway  # noqa: F401  (the gateway fixture)

from services.cell.gateway_process import GatewayProcess
from services.cell.mes_client import MesClient
from services.io.blade_files import read_blade_scan

REG = {"job_order": "WO-U", "equipment": "CELL-IT", "blade_serial": "BS-U", "blade": "nuclear-900"}


def test_registration_of_an_uploaded_scan(
    cell: Any,
    gateway: tuple[GatewayProcess, MesClient],  # noqa: F811  (the fixture imported above)
    tmp_path: Path,
) -> None:
    _, mes = gateway
    _ready(mes)
    job = mes.submit_calibration(
        {"job_order": "WO-U", "equipment": "CELL-IT", "poses": _poses(20, 7), "seed": 7}
    )
    done = mes.wait(job["href"], 90.0, poll_s=0.2)
    assert done["status"] == "succeeded", done["error"]
    cal = done["result"]["id"]
    raster = {"strips_per_side": 2, "spacing": 40.0}

    scanned = mes.post("/v1/blade-registrations", {**REG, "calibration": cal, "raster": raster}).json()
    scanned = mes.wait(scanned["href"], 120.0, poll_s=0.2)
    assert scanned["status"] == "succeeded", (scanned["error"], scanned["message"])
    archive = Path(scanned["outcome"]["scan"]["archive"])
    taken = read_blade_scan(archive)

    upload = mes.http.post(
        "/v1/blade-scans",
        params={"name": "scan-of-bs-u"},
        content=archive.read_bytes(),
        headers={"Content-Type": "application/vnd.grindcell.blade-scan+npz"},
    )
    assert upload.status_code == 201, upload.text
    assert upload.json()["summary"]["points"] == len(taken.points_S)

    body = {
        **REG,
        "calibration": cal,
        "raster": raster,
        "scan_source": "upload",
        "scan_id": upload.json()["id"],
    }
    r = mes.http.post("/v1/blade-registrations", json=body, headers={"X-Correlation-ID": "mes-it-upload"})
    assert r.status_code == 202, r.text
    reg = mes.wait(r.json()["href"], 120.0, poll_s=0.2)
    assert reg["status"] == "succeeded", (reg["error"], reg["message"])
    assert reg["correlation_id"] == "mes-it-upload"
    scan = reg["outcome"]["scan"]
    assert scan["source"] == "inline" and scan["archive"] is None
    assert (scan["n_poses"], scan["n_points"]) == (len(taken.q), len(taken.points_S))
    # The same scan on the same calibration: the same clamping, to well under a micrometre.
    same = [
        abs(a - b)
        for ra, rb in zip(
            reg["outcome"]["registration"]["T_E_W"], scanned["outcome"]["registration"]["T_E_W"], strict=True
        )
        for a, b in zip(ra, rb, strict=True)
    ]
    assert max(same) < 1e-3, same
    assert mes.get(reg["targets"]["rapid"]).text.startswith("MODULE GrindPath")
