"""``abb-rws1://HOST:PORT`` / ``abb-rws2://HOST:PORT``: which controller, in which RWS version."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

from libcal._validation import FloatArray
from services.robot_adapter.abb.rws import RwsRobot
from services.robot_adapter.abb.rws_client import RwsClient
from services.robot_adapter.abb.rws_dialect import DIALECTS, Dialect

#: The schemes of a robot URL and the RWS version each names.
SCHEMES = {"abb-rws1": "rws1", "abb-rws2": "rws2"}
#: Default ports: RWS 1.0 over HTTP, RWS 2.0 over HTTPS.
DEFAULT_PORTS = {"rws1": 80, "rws2": 443}


@dataclass(frozen=True)
class RobotUrl:
    """A parsed robot URL."""

    dialect: Dialect
    host: str
    port: int


def parse_robot_url(url: str) -> RobotUrl:
    """``abb-rws1://HOST[:PORT]`` or ``abb-rws2://HOST[:PORT]``; ValueError naming the problem."""
    parts = urlsplit(url)
    if parts.scheme not in SCHEMES:
        raise ValueError(f"robot URL {url!r}: the scheme must be abb-rws1:// or abb-rws2://")
    if not parts.hostname:
        raise ValueError(f"robot URL {url!r}: no host")
    if parts.path not in ("", "/") or parts.query or parts.username:
        raise ValueError(f"robot URL {url!r}: expected only HOST:PORT after the scheme")
    try:
        port = parts.port
    except ValueError:
        raise ValueError(f"robot URL {url!r}: the port is not a number in 1..65535") from None
    version = SCHEMES[parts.scheme]
    return RobotUrl(DIALECTS[version], parts.hostname, port or DEFAULT_PORTS[version])


def connect_rws(
    url: str,
    joint_limits: FloatArray,
    *,
    user: str,
    password: str,
    ca: Path | None,
    insecure: bool,
    timeout_s: float,
    move_timeout_s: float,
    simulation_truth: bool,
) -> RwsRobot:
    """The RWS driver of the controller at ``url``; no request is sent yet."""
    where = parse_robot_url(url)
    verify: Path | bool = ca if ca is not None else not insecure
    client = RwsClient(
        where.dialect, where.host, where.port, user, password, verify=verify, timeout_s=timeout_s
    )
    return RwsRobot(client, joint_limits, move_timeout_s=move_timeout_s, simulation_truth=simulation_truth)
