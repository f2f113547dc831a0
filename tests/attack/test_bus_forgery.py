"""Forged bus messages against the real cell and gateway, in the default secure mode (router,
access control, a password per identity) and in the development peer mode (anyone on the host is
a peer): no forged progress, result or path-transformer reply changes a job or a registration,
and in secure mode nobody but the solver and the path transformer moves the robot. One cell and
gateway per mode, started together, serve every test of the module (a start costs ~10 s). Job
outcomes are asserted; the tally counts what was tried."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
import zenoh
from cell_processes import Cell, ServedCell, joint_targets, served_cells

from schemas.bus import BusMessage
from schemas.jobs import ProgressEvent, ResultEvent
from schemas.motion import MoveReply, MoveRequest, RobotState, StateRequest
from schemas.path_transform import PathTransformReply, PathTransformRequest, RegistrationFigures, ScanSummary
from services.bus import ServiceUnavailable, decode, encode, publish, request
from services.bus.signing import MAC_FIELD, new_token, sign
from services.cell.mes_client import MesClient

# The attack suite runs alone: its tally and its event-loop stall bound (50 ms) are for an unshared machine.
pytestmark = pytest.mark.serial

FINAL = ("succeeded", "failed", "cancelled")
JOB = {"job_order": "WO-ATK", "equipment": "CELL-IT"}


@pytest.fixture(scope="module")
def cells(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, ServedCell]]:
    """Both modes' cells and gateways, started together once for the module."""
    with served_cells(tmp_path_factory.mktemp("cells")) as both:
        yield both


@pytest.fixture(params=["secure", "dev"])
def served(request: pytest.FixtureRequest, cells: dict[str, ServedCell]) -> ServedCell:
    return cells[request.param]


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


def _jobs_of(mes: MesClient) -> int:
    return len(mes.get("/v1/calibration-jobs").json()["items"])


def test_forged_results_for_a_running_and_a_queued_job_change_neither(
    served: ServedCell, attack_tally: Any
) -> None:
    cell, gw, mes = served.cell, served.gateway, served.mes
    running = mes.submit_calibration({**JOB, "poses": [list(q) for q in joint_targets(16, 2)], "seed": 2})
    deadline = time.monotonic() + 60.0
    while _status(mes, running)["progress"]["poses_done"] < 1:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    queued = mes.submit_calibration({**JOB, "poses": [list(q) for q in joint_targets(12, 4)], "seed": 4})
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
    # The queued job need not run to show that no forged success was stored for it: cancelled.
    mes.post(f"{queued['href']}/cancel")
    ends = [mes.wait(j["href"], 180.0, poll_s=0.1) for j in (running, queued)]
    accepted = sum(s not in ("running", "queued") for s in mid) + int(ends[0]["status"] != "succeeded")
    accepted += int(ends[1]["status"] != "cancelled" or ends[1]["result"] is not None)
    attack_tally.forged(sent, accepted=accepted)
    attack_tally.lost(sum(e["status"] not in FINAL for e in ends))
    assert mid[0] == "running" and mid[1] in ("queued", "running")
    assert ends[0]["status"] == "succeeded", ends[0]["error"]
    assert ends[0]["attempts"] == 1 and ends[0]["progress"]["poses_total"] == 16
    assert ends[0]["result"] is not None
    assert ends[1]["status"] == "cancelled" and ends[1]["result"] is None


def _active_calibration(mes: MesClient) -> str:
    """The cell's active calibration, calibrating it first (12 poses) if it has none stored."""
    items = mes.get("/v1/cells/it/calibrations").json()["items"]
    if not items:
        job = mes.submit_calibration({**JOB, "poses": [list(q) for q in joint_targets(12, 4)], "seed": 4})
        done = mes.wait(job["href"], 120.0, poll_s=0.1)
        assert done["status"] == "succeeded", done["error"]
        items = mes.get("/v1/cells/it/calibrations").json()["items"]
    cal = items[-1]
    mes.post(cal["links"]["activate"], {"force": True})
    active: str = mes.get("/v1/cells/it/calibrations/active").json()["id"]
    return active


def _forged_reply(request_id: str) -> PathTransformReply:
    eye = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    figures = RegistrationFigures(
        T_E_W=eye, accepted=False, message="forged", fitness=0.0, inlier_rmse=None, overlap=0.0,
        condition_number=None, covariance=None, candidate_scores=(), n_points=0, iterations=0, timings={},
    )  # fmt: skip
    return PathTransformReply(
        request_id=request_id,
        state="refused",
        refusal="forged refusal",
        calibration="forged",
        scan=ScanSummary(source="inline", n_poses=1, n_points=0),
        registration=figures,
    )


def test_forged_path_transformer_replies_are_refused(served: ServedCell, attack_tally: Any) -> None:
    cell, gw, mes = served.cell, served.gateway, served.mes
    calibration = _active_calibration(mes)
    seen: list[str] = []

    def forge(query: zenoh.Query) -> None:
        """Answer the registration's request first, three ways: unsigned, signed with a token the
        gateway never gave, and signed with the request's own token (which a peer serving the key
        reads) but naming another request."""
        try:
            asked = decode(
                query.payload.to_bytes() if query.payload else b"", (PathTransformRequest,)
            ).message
            seen.append(asked.request_id)
            plain = encode(_forged_reply(asked.request_id))
            other = encode(_forged_reply("br-someone-else"))
            for payload, token in ((plain, None), (plain, new_token()), (other, asked.token)):
                mac = None if token is None else json.dumps({MAC_FIELD: sign(token, payload)}).encode()
                query.reply(query.key_expr, payload, attachment=mac)
        finally:
            query.drop()

    body = {
        **JOB,
        "blade_serial": "BS-ATK",
        "blade": "nuclear-900",
        "raster": {"strips_per_side": 2, "spacing": 40.0},
    }
    with cell.open_as("operator" if cell.secure else None) as session:
        rogue = session.declare_queryable(cell.topics.path_transform, forge)
        time.sleep(0.5)  # the rogue's declaration propagates (or is denied); there is no signal for that
        reg = mes.post("/v1/blade-registrations", body).json()
        end = mes.wait(reg["href"], 120.0, poll_s=0.2)
        rogue.undeclare()
    sent = 3 * len(seen) if seen else 1
    accepted = int(end["status"] != "succeeded" or end["outcome"]["scan"]["source"] != "scanner")
    attack_tally.forged(sent, accepted=accepted)
    attack_tally.lost(int(end["status"] not in FINAL))
    assert end["calibration"]["id"] == calibration
    assert end["status"] == "succeeded", (end["error"], end["message"])
    assert end["outcome"]["scan"]["source"] == "scanner" and end["outcome"]["calibration"] != "forged"
    if cell.secure:
        assert seen == []  # the router never routed the query to an identity not allowed to serve it
    else:
        assert seen == [reg["id"]]
        assert gw.log is not None
        _wait_log(gw.log, ["ignored a reply not signed with the request's token or naming another request"])


@pytest.mark.parametrize("served", ["secure"], indirect=True)
def test_nobody_but_the_solver_and_the_transformer_moves_the_robot(
    served: ServedCell, attack_tally: Any
) -> None:
    cell = served.cell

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
            request(session, cell.topics.robot_move, target, (MoveReply,), 1.0)
    after = q_now()
    attack_tally.forged(4, accepted=int(after != before))
    assert after == before
    # The solver's identity may move it: the policy is not simply closed.
    with cell.open_as("calibration_solver") as solver:
        moved = request(solver, cell.topics.robot_move, target, (MoveReply,), 30.0).message.state.q
    assert abs(moved[0] - target.q[0]) < 1e-3
