"""The deployed router's access control, on a real router: deploy/zenoh-router.json5 in a
router-mode Zenoh session on loopback (listen endpoint and password file moved to the test's),
clients logging in with the services' usernames; and the several-cells configuration of
deploy/router_cells.py, whose per-cell identities cannot reach another cell's keys."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import zenoh
from deploy_scripts import router_cells
from pydantic import SecretStr

from schemas.topics import Topics
from services.bus import BusSettings, zenoh_config
from services.bus.acl import POLICY
from services.cell.ports import free_port
from services.healthcheck import token_present

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
CELL = Topics("line3")
#: Each identity's password in the router's dictionary file.
PASSWORDS = {identity: f"pw-{identity}-{i}" for i, identity in enumerate(POLICY)}

Client = Callable[..., zenoh.Session]


@pytest.fixture
def router(tmp_path: Path) -> Iterator[str]:
    """The deployed TCP router configuration, on a free loopback port; yields its endpoint."""
    users = tmp_path / "zenoh-users.txt"
    users.write_text("".join(f"{u}:{p}\n" for u, p in PASSWORDS.items()), encoding="utf-8")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    conf = zenoh.Config.from_file(str(DEPLOY / "zenoh-router.json5"))
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(users)))
    session = zenoh.open(conf)
    try:
        yield endpoint
    finally:
        session.close()


@pytest.fixture
def login(router: str) -> Iterator[Client]:
    """Open client sessions as an identity of the policy, as the services do (closed at the end)."""
    sessions: list[zenoh.Session] = []

    def open_as(identity: str, password: str | None = None) -> zenoh.Session:
        settings = BusSettings(
            cell_id=CELL.cell_id,
            mode="client",
            connect=(router,),
            username=identity,
            password=SecretStr(password or PASSWORDS[identity]),
            shared_memory=False,
        )
        sessions.append(zenoh.open(zenoh_config(settings)))
        return sessions[-1]

    yield open_as
    for session in reversed(sessions):
        session.close()


def _replies(session: zenoh.Session, key: str) -> list[bytes]:
    return [r.ok.payload.to_bytes() for r in session.get(key, payload=b"go", timeout=0.5) if r.ok is not None]


@pytest.fixture
def robot(login: Client) -> Iterator[list[bytes]]:
    """The robot adapter's identity serving ``robot/move``; yields the commands it received."""
    session = login("robot_adapter")
    received: list[bytes] = []

    def move(query: zenoh.Query) -> None:
        received.append(query.payload.to_bytes() if query.payload is not None else b"")
        query.reply(query.key_expr, b"moved")

    queryable = session.declare_queryable(CELL.robot_move, move)
    token = session.liveliness().declare_token(CELL.alive("robot_adapter"))
    time.sleep(0.3)
    yield received
    token.undeclare()
    queryable.undeclare()


@pytest.mark.parametrize("identity", ["calibration_solver", "path_transformer"])
def test_the_solver_and_the_path_transformer_can_move_the_robot(
    identity: str, login: Client, robot: list[bytes]
) -> None:
    caller = login(identity)
    time.sleep(0.2)
    assert _replies(caller, CELL.robot_move) == [b"moved"]
    assert robot == [b"go"]


@pytest.mark.parametrize("identity", ["gateway", "operator", "scanner_adapter"])
def test_others_cannot_move_the_robot(identity: str, login: Client, robot: list[bytes]) -> None:
    caller = login(identity)
    time.sleep(0.2)
    assert _replies(caller, CELL.robot_move) == []
    assert robot == [], "the denied command must not reach the robot adapter"


def test_nobody_but_the_robot_adapter_can_serve_the_robot_keys(login: Client) -> None:
    impostor = login("gateway")
    impostor.declare_queryable(CELL.robot_move, lambda q: q.reply(q.key_expr, b"fake"))
    solver = login("calibration_solver")
    time.sleep(0.3)
    assert _replies(solver, CELL.robot_move) == []


def test_only_the_solver_publishes_job_events(login: Client) -> None:
    gateway = login("gateway")
    received: list[bytes] = []
    gateway.declare_subscriber(CELL.calibration_progress, lambda s: received.append(s.payload.to_bytes()))
    solver, forger = login("calibration_solver"), login("scanner_adapter")
    time.sleep(0.3)
    forger.put(CELL.calibration_progress, b"forged")
    solver.put(CELL.calibration_progress, b"step 1")
    time.sleep(0.3)
    assert received == [b"step 1"]


def test_the_gateway_sees_the_services_tokens(login: Client, robot: list[bytes]) -> None:
    gateway = login("gateway")
    time.sleep(0.2)
    keys = [str(r.ok.key_expr) for r in gateway.liveliness().get(CELL.alive_any, timeout=1.0) if r.ok]
    assert keys == [CELL.alive("robot_adapter")]


def test_a_wrong_password_is_refused(login: Client) -> None:
    with pytest.raises(zenoh.ZError):
        login("calibration_solver", "not-the-password")


def test_the_healthcheck_finds_the_robot_adapter_with_its_own_identity(
    router: str, robot: list[bytes], monkeypatch: pytest.MonkeyPatch
) -> None:
    for name, value in {
        "CELL_ID": CELL.cell_id,
        "MODE": "client",
        "CONNECT": json.dumps([router]),
        "USERNAME": "robot_adapter",
        "PASSWORD": PASSWORDS["robot_adapter"],
        "SHARED_MEMORY": "false",
    }.items():
        monkeypatch.setenv(f"GRINDCELL_{name}", value)
    assert token_present("robot_adapter")
    assert not token_present("scanner_adapter"), "no scanner adapter is up"


# -- several cells on one router: deploy/router_cells.py ----------------------------------------
OTHER = Topics("line4")
CELLS = (CELL.cell_id, OTHER.cell_id)
CELL_PASSWORDS = {who: f"pw-{who}-{i}" for i, who in enumerate(router_cells.identities(CELLS))}


@pytest.fixture
def cells_login(tmp_path: Path) -> Iterator[Client]:
    """A router with the per-cell configuration of line3 and line4; logs in as ``<cell>.<role>``."""
    users = tmp_path / "zenoh-users.txt"
    users.write_text("".join(f"{u}:{p}\n" for u, p in CELL_PASSWORDS.items()), encoding="utf-8")
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    conf = zenoh.Config.from_json5(json.dumps(router_cells.router_config("tcp", CELLS)))
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(users)))
    router_session = zenoh.open(conf)
    sessions: list[zenoh.Session] = []

    def open_as(identity: str) -> zenoh.Session:
        settings = BusSettings(
            mode="client",
            connect=(endpoint,),
            username=identity,
            password=SecretStr(CELL_PASSWORDS.get(identity, "unknown")),
            shared_memory=False,
        )
        sessions.append(zenoh.open(zenoh_config(settings)))
        return sessions[-1]

    try:
        yield open_as
    finally:
        for session in reversed(sessions):
            session.close()
        router_session.close()


def _serve_robot(session: zenoh.Session, cell: Topics) -> list[bytes]:
    received: list[bytes] = []

    def move(query: zenoh.Query) -> None:
        received.append(query.payload.to_bytes() if query.payload is not None else b"")
        query.reply(query.key_expr, f"moved {cell.cell_id}".encode())

    session.declare_queryable(cell.robot_move, move)
    return received


def test_a_cells_solver_moves_its_own_robot_and_no_other_cells(cells_login: Client) -> None:
    robot3 = _serve_robot(cells_login("line3.robot_adapter"), CELL)
    robot4 = _serve_robot(cells_login("line4.robot_adapter"), OTHER)
    solver4 = cells_login("line4.calibration_solver")
    time.sleep(0.3)
    assert _replies(solver4, OTHER.robot_move) == [b"moved line4"]
    assert _replies(solver4, CELL.robot_move) == []
    assert (robot3, robot4) == ([], [b"go"]), "line4's solver reached line3's robot"


def test_a_cells_robot_adapter_cannot_serve_another_cells_robot(cells_login: Client) -> None:
    impostor = cells_login("line4.robot_adapter")
    impostor.declare_queryable(CELL.robot_move, lambda q: q.reply(q.key_expr, b"fake"))
    solver3 = cells_login("line3.calibration_solver")
    time.sleep(0.3)
    assert _replies(solver3, CELL.robot_move) == []


def test_a_cells_gateway_sees_only_its_own_cells_events_and_services(cells_login: Client) -> None:
    gateway3 = cells_login("line3.gateway")
    received: list[str] = []
    for cell in (CELL, OTHER):
        gateway3.declare_subscriber(cell.calibration_progress, lambda s: received.append(str(s.key_expr)))
    tokens_held = [  # kept: a dropped token is undeclared
        cells_login(f"{cell.cell_id}.robot_adapter").liveliness().declare_token(cell.alive("robot_adapter"))
        for cell in (CELL, OTHER)
    ]
    solver3, solver4 = cells_login("line3.calibration_solver"), cells_login("line4.calibration_solver")
    time.sleep(0.3)
    solver3.put(CELL.calibration_progress, b"step")
    solver4.put(OTHER.calibration_progress, b"step")
    solver4.put(CELL.calibration_progress, b"forged")
    time.sleep(0.3)
    assert received == [CELL.calibration_progress]

    def tokens(key: str) -> list[str]:
        return [str(r.ok.key_expr) for r in gateway3.liveliness().get(key, timeout=1.0) if r.ok]

    assert tokens(CELL.alive_any) == [CELL.alive("robot_adapter")]
    assert tokens(OTHER.alive_any) == [] and tokens("cell/*/alive/*") == []
    assert len(tokens_held) == 2


def test_role_wide_identities_are_not_on_a_cells_router(cells_login: Client) -> None:
    with pytest.raises(zenoh.ZError):
        cells_login("calibration_solver")
