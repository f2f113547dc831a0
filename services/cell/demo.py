"""The whole simulated cell driven as an MES would: every process and the gateway on loopback,
a calibration job and a blade registration (with a check view per path strip) through REST, the
figures printed, all stopped. The robot is the simulated one or an emulated ABB controller
(Robot Web Services 1.0 or 2.0)."""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from schemas.topics import SERVICES
from services.cell.gateway_process import GatewayProcess
from services.cell.launcher import Launcher, endpoints
from services.cell.mes_client import MesClient
from services.cell.ports import free_base_port
from services.cell.readiness import Child, startup_budget_s, wait_ready
from services.cell.rws_emulator import RwsEmulator

CELL = "demo"
#: A fast simulated cell: robot moves 20× faster than real, coarser scans, a small blade mesh.
CELL_ENV = {
    "GRINDCELL_LEASE_MS": "1000",
    "GRINDCELL_ROBOT_TIME_SCALE": "0.05",
    "GRINDCELL_SCANNER_PITCH_SCALE": "4",
    "GRINDCELL_BLADE_N_SPAN": "60",
    "GRINDCELL_BLADE_N_CHORD": "40",
    "GRINDCELL_SCANNER_BLADE_RAYS": "[200, 120]",
    "GRINDCELL_TRANSFORMER_MODEL_SPACING": "1.5",
    "GRINDCELL_LOG_LEVEL": "WARNING",
}


def _wait_cell(mes: MesClient, gateway: GatewayProcess, cell: list[Child], gw: Child) -> float:
    """Wait until the gateway answers and sees every service of the cell on the bus, then until it
    is ready (database and solver); the seconds since the processes were started. One deadline
    for all five processes (:func:`startup_budget_s`); a process that does not come up is named
    with its log (:class:`~services.cell.readiness.StartupError`)."""
    budget = startup_budget_s(len(cell) + 1)
    start = time.monotonic()
    wait_ready([gw], lambda: {"gateway"} if gateway.answers() else set(), budget, "answering")

    def present() -> set[str]:
        response = mes.http.get(f"/v1/cells/{CELL}/services")
        return set(response.json()["present"]) if response.status_code == 200 else set()

    wait_ready(cell, present, budget - (time.monotonic() - start), "on the bus")

    def ready() -> set[str]:
        return {"gateway"} if mes.http.get("/readyz").status_code == 200 else set()

    wait_ready([gw], ready, budget - (time.monotonic() - start), "ready (GET /readyz)")
    return time.monotonic() - start


def _progress(say: Callable[[str], None]) -> Callable[[dict[str, Any]], None]:
    def show(job: dict[str, Any]) -> None:
        p = job["progress"]
        say(
            f"  {job['status']:<10} {p['phase'] or '':<10} "
            f"{p['poses_done']:>3}/{p['poses_total'] or '?'}  {p['message']}"
        )

    return show


#: The robots of the demo: the simulated robot, or the emulated ABB controller of either RWS version
#: (``python -m emulators.abb_rws``, the same simulated robot behind Robot Web Services).
DEMO_ROBOTS = ("simulated", "emulated-rws1", "emulated-rws2")


def run_demo(
    out: Path, say: Callable[[str], None], poses: int = 24, robot: str = "simulated"
) -> dict[str, Any]:
    """Run the demo into ``out`` with ``robot`` (one of :data:`DEMO_ROBOTS`); the figures it
    printed, as data."""
    if robot not in DEMO_ROBOTS:
        raise ValueError(f"robot: expected one of {', '.join(DEMO_ROBOTS)}, got {robot!r}")
    out.mkdir(parents=True, exist_ok=True)
    logs = out / "logs"
    if robot == "simulated":
        return _run_cell(out, logs, say, poses, {})
    logs.mkdir(parents=True, exist_ok=True)
    with RwsEmulator(robot.removeprefix("emulated-"), CELL_ENV, log=logs / "rws-emulator.log") as emulator:
        say(f"robot: the emulated ABB controller at {emulator.url} (python -m emulators.abb_rws)")
        return _run_cell(out, logs, say, poses, emulator.robot_env())


def _run_cell(
    out: Path, logs: Path, say: Callable[[str], None], poses: int, robot_env: dict[str, str]
) -> dict[str, Any]:
    base = free_base_port(5)
    env = {
        **CELL_ENV,
        **robot_env,
        "GRINDCELL_SOLVER_ARCHIVE_DIR": str(out / "runs"),
        "GRINDCELL_TRANSFORMER_ARCHIVE_DIR": str(out / "transforms"),
        "GRINDCELL_DATA_DIR": str(out / "store"),
    }
    launcher = Launcher(CELL, base, extra_env=env, max_restarts=0, log_dir=logs, credentials=out / "bus")
    key = "gck_" + secrets.token_urlsafe(24)
    gateway = GatewayProcess(
        CELL,
        base + len(SERVICES),
        out / "gateway",
        endpoints(base),
        key,
        {
            **launcher.client_env("gateway"),
            "GRINDCELL_LEASE_MS": "1000",
            "GRINDCELL_LOG_LEVEL": "WARNING",
            "GRINDCELL_SOLVER_ARCHIVE_DIR": env["GRINDCELL_SOLVER_ARCHIVE_DIR"],
        },
        log=logs / "gateway.log",
    )
    say(
        f"starting the cell (robot, scanner, solver, path transformer) and the gateway on {gateway.url}"
        f" (logs in {logs})"
    )
    launcher.start()
    try:
        gw = gateway.launch()
        mes = MesClient(gateway.url, key)
        try:
            seconds = _wait_cell(mes, gateway, launcher.children(), gw)
            say(f"cell and gateway up in {seconds:.1f} s")
            return {**_mes_session(mes, gateway.url, out, say, poses), "startup_s": seconds}
        finally:
            mes.close()
    finally:
        say("stopping the gateway and the cell")
        gateway.stop()
        launcher.stop()


def _mes_session(
    mes: MesClient, url: str, out: Path, say: Callable[[str], None], poses: int
) -> dict[str, Any]:
    say(f"services present: {', '.join(mes.get(f'/v1/cells/{CELL}/services').json()['present'])}")
    body = {
        "job_order": "WO-DEMO-1",
        "equipment": "GRIND-CELL-DEMO",
        "blade_serial": "BLD-0001",
        "plan": poses,
        "seed": 1,
    }
    job = mes.submit_calibration(body, key="demo-calibration-1")
    say(f"POST /v1/calibration-jobs → 202, Location {job['href']}")
    job = mes.wait(job["href"], 300.0, on_change=_progress(say), poll_s=0.5)
    if job["status"] != "succeeded":
        raise RuntimeError(f"calibration job {job['status']}: {job['error']}")
    cal = mes.get(job["result"]["href"]).json()
    doc = mes.get(f"{job['result']['href']}/document").json()
    kfold = (doc.get("holdout") or {}).get("kfold") or {}
    verdict = cal["verdict"]
    say(
        f"calibration {cal['id']}: {len(cal['identified'])} of "
        f"{len(cal['identified']) + len(cal['fixed'])} parameters, "
        f"fit RMS {cal['residual_rms_mm']:.4f} mm, condition number {cal['condition_number']:.0f}"
    )
    if kfold:
        say(
            f"  k-fold held-out: RMS {kfold['rms']:.4f} mm, max {kfold['max']:.4f} mm over {kfold['n']} poses"
        )
    forced = not (verdict and verdict["accepted"])
    say(f"  verdict: {'NO-GO, failed ' + str(verdict and verdict['failed']) if forced else 'GO'}")
    activation = mes.post(cal["links"]["activate"], {"force": forced}).json()
    say(f"activated version {activation['version']}{' (forced)' if forced else ''}")
    report = out / "calibration-report.html"
    report.write_text(mes.get(job["report"]).text)
    say(f"report: {report}  (also {url}{job['report']})")
    reg_body = {
        "job_order": "WO-DEMO-1",
        "equipment": "GRIND-CELL-DEMO",
        "blade_serial": "BLD-0001",
        "blade": "nuclear-900",
        "raster": {"strips_per_side": 2, "spacing": 40.0},
        "check_views_per_strip": 1,
    }
    reg = mes.post("/v1/blade-registrations", reg_body, key="demo-registration-1").json()
    say(f"POST /v1/blade-registrations → 202, Location {reg['href']}")
    reg = mes.wait(reg["href"], 300.0, poll_s=0.5)
    figures: dict[str, Any] = {"calibration": cal, "registration": reg}
    if reg["status"] != "succeeded":
        say(f"registration {reg['status']}: {reg['error'] and reg['error']['detail']}")
        return figures
    r = reg["outcome"]["registration"]
    say(
        f"registration: fitness {r['fitness']:.3f}, inlier RMSE {r['inlier_rmse']:.4f} mm, "
        f"overlap {r['overlap']:.2f}, "
        f"{reg['outcome']['n_waypoints']} waypoints, feasible {reg['outcome']['feasible']}"
    )
    checks = reg["outcome"].get("check_views")
    if checks:
        shift = "-" if checks["shift_median"] is None else f"{1e3 * checks['shift_median']:.0f}"
        top = "-" if checks["shift_max"] is None else f"{1e3 * checks['shift_max']:.0f}"
        say(
            f"check views: {checks['n_accepted']} of {checks['n_views']} accepted "
            f"({checks['per_strip']} per strip, {checks['retract']:.0f} mm off the belt), clamping "
            f"refined by {shift} µm median, {top} µm at most"
        )
        for message in checks["messages"]:
            say(f"  {message}")
    rapid = out / "GrindPath.mod"
    rapid.write_text(mes.get(reg["targets"]["rapid"]).text)
    say(f"robot targets: {rapid} (RAPID); CSV and JSON at {url}{reg['href']}/targets")
    return figures
