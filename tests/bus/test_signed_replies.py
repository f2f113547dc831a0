"""A request carrying a per-request token takes only the reply signed with it that names it: a
second queryable on the key (anyone, in the development peer mode) cannot answer in its place."""

from __future__ import annotations

import json
import time
from typing import Any

import pytest
import zenoh

from schemas.path_transform import (
    PathTransformReply,
    PathTransformRequest,
    RegistrationFigures,
    ScanSummary,
)
from schemas.topics import Topics
from services.bus import Frame, Route, ServiceHost, encode, request
from services.bus.errors import UnverifiedReply
from services.bus.rpc import Reply
from services.bus.signing import MAC_FIELD, new_token, sign

T = Topics("t1")
EYE = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))


def _reply(request_id: str, calibration: str) -> PathTransformReply:
    figures = RegistrationFigures(
        T_E_W=EYE, accepted=True, message="ok", fitness=0.9, inlier_rmse=0.03, overlap=0.7,
        condition_number=10.0, covariance=None, candidate_scores=(0.9,), n_points=100, iterations=3,
        timings={},
    )  # fmt: skip
    return PathTransformReply(
        request_id=request_id,
        state="transformed",
        calibration=calibration,
        scan=ScanSummary(source="scanner", n_poses=4, n_points=100),
        registration=figures,
    )


def _genuine(frame: Frame[Any]) -> Reply:
    time.sleep(0.2)  # the forger answers first
    return _reply(frame.message.request_id, "genuine"), {}


def _forger(query: zenoh.Query) -> None:
    """Replies unsigned, signed with another token, and signed with the request's own but naming
    another request."""
    token = json.loads(query.payload.to_bytes())["token"] if query.payload else None
    plain, other = encode(_reply("r1", "forged")), encode(_reply("r2", "forged"))
    for payload, key in ((plain, None), (plain, new_token()), (other, token)):
        mac = None if key is None else json.dumps({MAC_FIELD: sign(key, payload)}).encode()
        query.reply(query.key_expr, payload, attachment=mac)
    query.drop()


def _ask(session: zenoh.Session) -> Frame[Any]:
    message = PathTransformRequest(request_id="r1", blade="nuclear-900", token=new_token())
    return request(session, T.path_transform, message, (PathTransformReply,), 5.0, token=message.token)


def test_only_the_reply_signed_for_the_request_is_taken(peers: Any, caplog: Any) -> None:
    server, client, _ = peers
    with ServiceHost(server, T, "path_transformer") as host:
        host.serve(Route(T.path_transform, (PathTransformRequest,), _genuine))
        rogue = server.declare_queryable(T.path_transform, _forger)
        time.sleep(0.2)
        reply = _ask(client)
        rogue.undeclare()
    assert reply.message.calibration == "genuine" and reply.message.request_id == "r1"
    assert caplog.text.count("ignored a reply not signed with the request's token") == 3


def test_only_forged_replies_are_refused(peers: Any) -> None:
    server, client, _ = peers
    rogue = server.declare_queryable(T.path_transform, _forger)
    time.sleep(0.2)
    with pytest.raises(UnverifiedReply, match="3 reply"):
        _ask(client)
    rogue.undeclare()
