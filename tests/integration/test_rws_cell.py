"""The cell against the emulated ABB controllers (RWS 1.0 and 2.0) through the gateway, as an MES
drives it: a calibration job and a blade registration equal to the simulated robot's run (same
poses, same seeds) to 1e-9, and the controller's faults each a clear job error within 2 s."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cell_processes import ADMIN, wait_ready_http
from test_gateway import _poses
from tests_integration_support import BLADE_MESH, CELL, MODEL_SPACING, free_base_port

from schemas.topics import Topics
from services.bus import bus_session, live_services
from services.cell.gateway_process import GatewayProcess
from services.cell.launcher import DEFAULT_SERVICES, Launcher
from services.cell.mes_client import MesClient
from services.cell.readiness import startup_budget_s, wait_ready
from services.cell.rws_emulator import RwsEmulator

ROBOT = {"GRINDCELL_ROBOT_TIME_SCALE": "0.05", "GRINDCELL_ROBOT_SEED": "3"}


def _env(tmp: Path) -> dict[str, str]:
    return {
        **ROBOT,
        "GRINDCELL_LEASE_MS": "1000",
        "GRINDCELL_SCANNER_PITCH_SCALE": "4",
        "GRINDCELL_SOLVER_ARCHIVE_DIR": str(tmp / "runs"),
        "GRINDCELL_SOLVER_SCAN_TIMEOUT_S": "5",
        "GRINDCELL_BLADE_N_SPAN": str(BLADE_MESH[0]),
        "GRINDCELL_BLADE_N_CHORD": str(BLADE_MESH[1]),
        "GRINDCELL_SCANNER_BLADE_RAYS": "[200, 120]",
        "GRINDCELL_TRANSFORMER_MODEL_SPACING": str(MODEL_SPACING),
        "GRINDCELL_TRANSFORMER_ARCHIVE_DIR": str(tmp / "transforms"),
        "GRINDCELL_DATA_DIR": str(tmp / "store"),
        "GRINDCELL_LOG_LEVEL": "INFO",
    }


@contextmanager
def _cell(tmp: Path, robot: str) -> Iterator[tuple[MesClient, RwsEmulator | None]]:
    """The cell's processes and the gateway on loopback, the robot adapter on ``robot``
    (``simulated``, ``rws1``, ``rws2``: then an emulated controller started first)."""
    emulator = None if robot == "simulated" else RwsEmulator(robot, ROBOT, log=tmp / "emulator.log").start()
    base = free_base_port()
    env = _env(tmp) | ({} if emulator is None else emulator.robot_env())
    launcher = Launcher(
        CELL, base, extra_env=env, max_restarts=0, log_dir=tmp / "logs", credentials=tmp / "bus"
    )
    gateway = None
    try:
        launcher.start()
        with bus_session(launcher.client_settings("operator", lease_ms=1000)) as session:
            topics = Topics(CELL)
            budget = startup_budget_s(len(DEFAULT_SERVICES))
            wait_ready(launcher.children(), lambda: live_services(session, topics, 0.5), budget, "alive")
        gateway = GatewayProcess(
            CELL,
            free_base_port(1),
            tmp / "gw",
            [],
            ADMIN,
            {
                **launcher.client_env("gateway"),
                "GRINDCELL_LEASE_MS": "1000",
                "GRINDCELL_SOLVER_ARCHIVE_DIR": env["GRINDCELL_SOLVER_ARCHIVE_DIR"],
            },
        )
        gateway.start()
        mes = MesClient(gateway.url, ADMIN)
        wait_ready_http(mes)
        try:
            yield mes, emulator
        finally:
            mes.close()
    finally:
        if gateway is not None:
            gateway.stop()
        launcher.stop()
        if emulator is not None:
            emulator.stop()


def _calibrate_and_register(mes: MesClient) -> tuple[dict[str, Any], dict[str, Any]]:
    body = {"job_order": "WO-RWS", "equipment": "CELL-IT", "poses": _poses(20, 4), "seed": 4}
    done = mes.wait(mes.submit_calibration(body)["href"], 120.0, poll_s=0.1)
    assert done["status"] == "succeeded", done["error"]
    cal = mes.get(done["result"]["href"]).json()
    mes.post(cal["links"]["activate"], {"force": True})
    reg_body = {
        "job_order": "WO-RWS",
        "equipment": "CELL-IT",
        "blade": "nuclear-900",
        "raster": {"strips_per_side": 2, "spacing": 40.0},
    }
    reg = mes.wait(mes.post("/v1/blade-registrations", reg_body).json()["href"], 120.0, poll_s=0.2)
    assert reg["status"] == "succeeded", (reg["error"], reg["message"])
    return mes.get(cal["links"]["self"] + "/document").json(), reg["outcome"]


def _numbers(doc: Any, path: str = "") -> dict[str, float]:
    """Every number of a JSON document by its path (strings — ids, stamps, digests — left out)."""
    if isinstance(doc, dict):
        return {k: v for key, value in doc.items() for k, v in _numbers(value, f"{path}.{key}").items()}
    if isinstance(doc, list):
        return {k: v for i, value in enumerate(doc) for k, v in _numbers(value, f"{path}[{i}]").items()}
    if isinstance(doc, bool) or not isinstance(doc, int | float):
        return {}
    return {path: float(doc)}


def _run(tmp: Path, robot: str) -> tuple[dict[str, float], dict[str, float]]:
    with _cell(tmp / robot, robot) as (mes, _):
        cal, outcome = _calibrate_and_register(mes)
    return _numbers(cal), _numbers(outcome)


#: Wall-clock figures (the registration's timings, durations) that no two runs share.
CLOCK = ("timings", "duration", "elapsed")


def _time_figures(numbers: dict[str, float]) -> dict[str, float]:
    """``numbers`` without the wall-clock figures."""
    return {k: v for k, v in numbers.items() if not any(w in k for w in CLOCK)}


def test_calibration_and_registration_over_rws_equal_the_simulated_robot(tmp_path: Path) -> None:
    reference = [_time_figures(n) for n in _run(tmp_path, "simulated")]
    assert len(reference[0]) > 100 and len(reference[1]) > 10
    for robot in ("rws1", "rws2"):
        got = [_time_figures(n) for n in _run(tmp_path, robot)]
        for want_doc, got_doc in zip(reference, got, strict=True):
            assert got_doc.keys() == want_doc.keys()
            keys = sorted(want_doc)
            diff = np.abs(np.array([got_doc[k] for k in keys]) - np.array([want_doc[k] for k in keys]))
            worst = [f"{keys[i]} by {diff[i]:.3g}" for i in np.argsort(-diff)[:8]]
            assert diff.max() <= 1e-9, f"{robot}: " + ", ".join(worst)  # measured: 0.0 for all


def _stored(mes: MesClient) -> int:
    return len(mes.get(f"/v1/cells/{CELL}/calibrations").json()["items"])


FAULTS = [
    ("manual", "auto", "manual mode (MANR)"),
    ("motors-off", "motors-on", "the motors are off"),
    ("mastership-held", "mastership-free", "another client holds the mastership"),
    ("rapid-stopped", "rapid-running", "RAPID is stopped"),
    ("auth-fail", "auth-ok", "refused the credentials of RWS user"),
]


@pytest.mark.parametrize("robot", ["rws1", "rws2"])
def test_controller_faults_fail_the_job_fast_store_nothing_and_the_next_job_works(
    tmp_path: Path, robot: str
) -> None:
    body = {"job_order": "WO-F", "equipment": "CELL-IT", "poses": _poses(20, 5), "seed": 5}
    with _cell(tmp_path, robot) as (mes, emulator):
        assert emulator is not None
        before = _stored(mes)
        for switch, undo, message in FAULTS:
            emulator.switch(switch)
            job = mes.submit_calibration({**body, "job_order": f"WO-{switch}"})
            end = _wait_failed(mes, job["href"])
            assert message in end["error"]["detail"], (switch, end["error"])
            emulator.switch(undo)
        # the connection drops once the third move is done: the job fails within 2 s of pose 2's end
        emulator.switch("drop-after-moves 3")
        job = mes.submit_calibration({**body, "job_order": "WO-drop"})
        deadline = time.monotonic() + 60.0
        while (s := mes.get(job["href"]).json())["status"] != "failed" and s["progress"]["poses_done"] < 2:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        end = _wait_failed(mes, job["href"])
        assert "connection failed" in end["error"]["detail"], end["error"]
        emulator.switch("reconnect")
        assert _stored(mes) == before
        done = mes.wait(mes.submit_calibration(body)["href"], 120.0, poll_s=0.1)
        assert done["status"] == "succeeded", done["error"]
        assert _stored(mes) == before + 1


def _wait_failed(mes: MesClient, href: str) -> dict[str, Any]:
    """The job once failed; within 2 s of running (of now, when it already runs)."""
    deadline = time.monotonic() + 30.0
    while (job := mes.get(href).json())["status"] == "queued":
        assert time.monotonic() < deadline, job
        time.sleep(0.02)
    start = time.monotonic()
    while (job := mes.get(href).json())["status"] not in ("failed", "succeeded", "cancelled"):
        assert time.monotonic() - start < 2.0, job
        time.sleep(0.02)
    assert job["status"] == "failed", job
    return job
