"""The gateway's faults across the real processes, with the job outcomes asserted: frozen (SIGSTOP)
8 s while a job ends, and killed (SIGKILL) while a job finishes — the job is completed from the
solver's kept result both times, never failed falsely nor run again."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path
from typing import Any

from cell_processes import Cell, joint_targets, running_gateway, wait_ready_http

from services.cell.client import JobFollower
from services.cell.mes_client import MesClient

FREEZE_S = 8.0


def _running_job(mes: MesClient) -> dict[str, Any]:
    """A job that calibrates (the poses and seed of test_calibration_job), once it is measuring."""
    poses = [list(q) for q in joint_targets(14, 3)]
    job = mes.submit_calibration({"job_order": "WO-D", "equipment": "CELL-IT", "poses": poses, "seed": 5})
    deadline = time.monotonic() + 60.0
    while mes.get(job["href"]).json()["progress"]["poses_done"] < 1:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    return job


def _assert_completed_once(mes: MesClient, job: dict[str, Any], cell: Cell, n: int) -> None:
    end = mes.wait(job["href"], 180.0, poll_s=0.2)
    assert end["status"] == "succeeded", end["error"]
    assert end["attempts"] == 1 and end["result"] is not None and end["progress"]["poses_total"] == n
    assert (cell.archive / job["id"] / "result.json").is_file()


def test_a_gateway_frozen_8_s_while_the_job_ends_completes_it(cell: Cell, tmp_path: Path) -> None:
    follower = JobFollower(cell.session, cell.topics)
    with running_gateway(cell, tmp_path / "gw") as (gw, mes):
        wait_ready_http(mes)
        job = _running_job(mes)
        assert gw.process is not None
        os.kill(gw.process.pid, signal.SIGSTOP)
        frozen = time.monotonic()
        try:
            assert follower.wait(job["id"], 120.0).state == "succeeded"  # it ended meanwhile
            time.sleep(max(0.0, FREEZE_S - (time.monotonic() - frozen)))  # the freeze is the fault
        finally:
            os.kill(gw.process.pid, signal.SIGCONT)
        _assert_completed_once(mes, job, cell, 14)
    follower.close()


def test_a_job_finishing_while_the_gateway_is_killed_is_completed_not_run_again(
    cell: Cell, tmp_path: Path
) -> None:
    follower = JobFollower(cell.session, cell.topics)
    with running_gateway(cell, tmp_path / "gw") as (gw, mes):
        wait_ready_http(mes)
        job = _running_job(mes)
        gw.kill()
        assert follower.wait(job["id"], 120.0).state == "succeeded"  # finished during the outage
        gw.start()
        _assert_completed_once(mes, job, cell, 14)
    follower.close()
