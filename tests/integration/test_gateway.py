"""An MES over REST against the real processes: gateway (uvicorn) + solver + adapters on loopback."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cell_processes import running_gateway, wait_ready_http

from libcal import MeasurementVolume
from libcal.planning import physical_poses
from libcal.simulation import paper_cell
from services.cell.gateway_process import GatewayProcess
from services.cell.mes_client import MesClient


def _poses(n: int, seed: int) -> list[list[float]]:
    return physical_poses(paper_cell()[1], MeasurementVolume(), n, np.random.default_rng(seed)).tolist()


@pytest.fixture
def gateway(cell: Any, tmp_path: Path) -> Iterator[tuple[GatewayProcess, MesClient]]:
    with running_gateway(cell, tmp_path / "gw") as (gw, client):
        yield gw, client


_ready = wait_ready_http


def test_mes_job_progress_result_activation(gateway: tuple[GatewayProcess, MesClient]) -> None:
    _, mes = gateway
    _ready(mes)
    body = {
        "job_order": "WO-77",
        "equipment": "CELL-IT",
        "blade_serial": "BS-1",
        "poses": _poses(20, 4),
        "seed": 4,
    }
    job = mes.submit_calibration(body, key="mes-77")
    assert job["status"] == "queued" and job["job_order"] == "WO-77"
    seen: list[dict[str, Any]] = []
    done = mes.wait(job["href"], 90.0, on_change=seen.append, poll_s=0.05)
    assert done["status"] == "succeeded", done["error"]
    assert any(s["status"] == "running" and 0 < s["progress"]["poses_done"] < 20 for s in seen)
    assert (done["job_order"], done["equipment"], done["blade_serial"]) == ("WO-77", "CELL-IT", "BS-1")
    cal = mes.get(done["result"]["href"]).json()
    assert cal["verdict"] is not None
    activation = mes.post(cal["links"]["activate"], {"force": not cal["verdict"]["accepted"]}).json()
    assert activation["version"] == cal["version"]
    assert mes.get("/v1/cells/it/calibrations/active").json()["id"] == cal["id"]
    report = mes.get(done["report"])
    assert report.headers["content-type"].startswith("text/html") and "plot-centres" in report.text
    again = mes.submit_calibration(body, key="mes-77")
    assert again["id"] == job["id"]

    # The blade: scanned by the path transformer through the adapters, registered on the active
    # calibration, the raster path turned into robot targets; the MES downloads the RAPID module.
    reg_body = {
        "job_order": "WO-77",
        "equipment": "CELL-IT",
        "blade_serial": "BS-1",
        "blade": "nuclear-900",
        "raster": {"strips_per_side": 2, "spacing": 40.0},
    }
    reg = mes.post("/v1/blade-registrations", reg_body).json()
    assert reg["calibration"]["id"] == cal["id"]
    reg = mes.wait(reg["href"], 120.0, poll_s=0.2)
    assert reg["status"] == "succeeded", (reg["error"], reg["message"])
    assert reg["outcome"]["registration"]["accepted"] and reg["outcome"]["scan"]["source"] == "scanner"
    rapid = mes.get(reg["targets"]["rapid"])
    assert rapid.text.startswith("MODULE GrindPath") and "attachment" in rapid.headers["content-disposition"]
    assert mes.get(reg["targets"]["csv"]).text.count("\n") >= reg["outcome"]["n_waypoints"]
    state = mes.get("/v1/cells/it/robot/state").json()
    assert len(state["q"]) == 6


def test_gateway_killed_mid_job_and_restarted(gateway: tuple[GatewayProcess, MesClient]) -> None:
    gw, mes = gateway
    _ready(mes)
    body = {"job_order": "WO-1", "equipment": "CELL-IT", "poses": _poses(20, 5), "seed": 5}
    first = mes.submit_calibration(body)
    second = mes.submit_calibration({**body, "job_order": "WO-2", "seed": 6})
    deadline = time.monotonic() + 30.0
    while mes.get(first["href"]).json()["progress"]["poses_done"] < 3:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    gw.kill()
    gw.start()
    _ready(mes)
    ends = [mes.wait(j["href"], 120.0, poll_s=0.2) for j in (first, second)]
    for end in ends:
        assert end["status"] == "succeeded" or (end["status"] == "failed" and end["error"]["detail"]), end
    assert ends[0]["status"] == "succeeded", ends[0]["error"]
    listed = {j["id"] for j in mes.get("/v1/calibration-jobs").json()["items"]}
    assert {first["id"], second["id"]} <= listed


def test_solver_killed_fails_the_job_with_the_reason(
    cell: Any, gateway: tuple[GatewayProcess, MesClient]
) -> None:
    _, mes = gateway
    _ready(mes)
    job = mes.submit_calibration({"job_order": "WO-9", "equipment": "CELL-IT", "poses": _poses(20, 6)})
    deadline = time.monotonic() + 30.0
    while mes.get(job["href"]).json()["status"] != "running":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    cell.launcher.process("calibration_solver").kill()
    end = mes.wait(job["href"], 30.0, poll_s=0.1)
    assert end["status"] == "failed" and end["error"]["type"].endswith("/solver-lost")
