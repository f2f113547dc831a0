"""Forged bus messages against the real cell and gateway, in the default secure mode (router,
access control, a password per identity) and in the development peer mode (anyone on the host is
a peer): no forged progress or result changes a job, and in secure mode nobody but the solver and
the path transformer moves the robot. Job outcomes are asserted; the tally counts what was tried."""

from __future__ import annotations

import time
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
import zenoh
from cell_processes import Cell, joint_targets, running_cell, running_gateway, wait_ready_http

from schemas.bus import BusMessage
from schemas.jobs import ProgressEvent, ResultEvent
from schemas.motion import MoveReply, MoveRequest, RobotState, StateRequest
from services.bus import ServiceUnavailable, publish, request
from services.bus.signing import new_token
from services.cell.mes_client import MesClient

FINAL = ("succeeded", "failed", "cancelled")


@pytest.fixture(params=["secure", "dev"])
def cell(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Cell]:
    with running_cell(tmp_path, secure=request.param == "secure") as c:
        yield c


def _forgeries(job_id: str) -> list[BusMessage]:
    now = datetime.now(UTC)
    return [
        ResultEvent(job_id=job_id, state="failed", error="forged failure", stamp=now),
        ResultEvent(job_id=job_id, state="succeeded", dataset="/etc/passwd", stamp=now),
        ResultEvent(job_id=job_id, state="cancelled", error="forged cancel", stamp=now),
        ProgressEvent(job_id=job_id, state="measuring", pose_index=98, n_poses=99, stamp=now),
    ]


def _send(session: zenoh.Session, cell: Cell, messages: list[BusMessage]) -> None:
    for m in messages:
        key = (
            cell.topics.calibration_progress
            if isinstance(m, ProgressEvent)
            else cell.topics.calibration_result
        )
        publish(session, key, m)  # unsigned
        publish(session, key, m, token=new_token())  # signed, with a token the gateway never gave


def _wait_log(log: Path, needles: list[str], timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not all(n in (text := log.read_text(errors="replace")) for n in needles):
        assert time.monotonic() < deadline, [n for n in needles if n not in text]
        time.sleep(0.1)


def _status(mes: MesClient, job: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = mes.get(job["href"]).json()
    return out


def test_forged_results_for_a_running_and_a_queued_job_change_neither(
    cell: Cell, tmp_path: Path, attack_tally: Any
) -> None:
    with running_gateway(cell, tmp_path / "gw") as (gw, mes):
        wait_ready_http(mes)
        body = {"job_order": "WO-ATK", "equipment": "CELL-IT"}
        running = mes.submit_calibration(
            {**body, "poses": [list(q) for q in joint_targets(24, 2)], "seed": 2}
        )
        deadline = time.monotonic() + 60.0
        while _status(mes, running)["progress"]["poses_done"] < 1:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        queued = mes.submit_calibration({**body, "poses": [list(q) for q in joint_targets(20, 4)], "seed": 4})
        assert _status(mes, queued)["status"] == "queued"
        messages = _forgeries(running["id"]) + _forgeries(queued["id"])
        sent = 2 * len(messages)
        if cell.secure:
            with pytest.raises(zenoh.ZError), cell.open_as(None):
                pass  # an anonymous process cannot even join the bus
            sent += 1
            # An authenticated identity that is not the solver: the router drops its events.
            for who in ("operator", "gateway"):
                with cell.open_as(who) as session:
                    _send(session, cell, messages)
            sent += 2 * len(messages)
        else:
            with cell.open_as(None) as session:
                time.sleep(0.5)  # the anonymous peer's routes settle; there is no signal for that
                _send(session, cell, messages)
            # The forgeries reached the gateway, which refused them itself.
            assert gw.log is not None
            _wait_log(
                gw.log,
                [
                    f"for job {running['id']}: not signed with its dispatch token",
                    f"for job {queued['id']}: not active",
                ],
            )
        mid = (_status(mes, running)["status"], _status(mes, queued)["status"])
        ends = [mes.wait(j["href"], 180.0, poll_s=0.2) for j in (running, queued)]
    accepted = sum(s not in ("running", "queued") for s in mid) + sum(
        e["status"] != "succeeded" for e in ends
    )
    attack_tally.forged(sent, accepted=accepted)
    attack_tally.lost(sum(e["status"] not in FINAL for e in ends))
    assert mid[0] == "running" and mid[1] in ("queued", "running")
    for end, n in zip(ends, (24, 20), strict=True):
        assert end["status"] == "succeeded", end["error"]
        assert end["attempts"] == 1 and end["progress"]["poses_total"] == n and end["result"] is not None


@pytest.mark.parametrize("cell", ["secure"], indirect=True)
def test_nobody_but_the_solver_and_the_transformer_moves_the_robot(cell: Cell, attack_tally: Any) -> None:
    def q_now() -> tuple[float, ...]:
        reply = request(
            cell.session, cell.topics.robot_state, StateRequest(request_id="s"), (RobotState,), 5.0
        )
        return tuple(reply.message.q)

    before = q_now()
    target = MoveRequest(request_id="atk", q=tuple(x + 0.2 if i == 0 else x for i, x in enumerate(before)))
    # An anonymous session is refused by the secure router before it can try the move.
    with pytest.raises(zenoh.ZError), cell.open_as(None) as anonymous:
        request(anonymous, cell.topics.robot_move, target, (MoveReply,), 5.0)
    for who in ("operator", "gateway", "scanner_adapter"):
        with cell.open_as(who) as session, pytest.raises(ServiceUnavailable):
            request(session, cell.topics.robot_move, target, (MoveReply,), 2.0)
    after = q_now()
    attack_tally.forged(4, accepted=int(after != before))
    assert after == before
    # The solver's identity may move it: the policy is not simply closed.
    with cell.open_as("calibration_solver") as solver:
        moved = request(solver, cell.topics.robot_move, target, (MoveReply,), 30.0).message.state.q
    assert abs(moved[0] - target.q[0]) < 1e-3
