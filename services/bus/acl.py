"""Who may do what on the bus: the router's access-control policy, and its configuration files.

Each identity (a service, the gateway, an operator's ``grindcell cell`` session) gets *grants*: a
verb on a key expression of :mod:`schemas.topics` with the cell id wildcarded (``cell/*/...``).
A verb is the set of Zenoh messages, per direction at the router, that one side of a
request/reply, a publication or a liveliness token needs; everything else is denied
(``default_permission: "deny"``). The robot's command key ``robot/move`` is callable only by the
calibration solver and the path transformer; ``robot/sweep`` (a sweep about the current pose, for
a line profiler) only by the scanner adapter.

``python -m services.bus.acl`` writes the router configurations of ``deploy/`` from this table:
``zenoh-router.json5`` (TCP, username/password), ``zenoh-router.tls.json5`` (TLS,
username/password) and ``zenoh-router.mtls.json5`` (mutual TLS, identity by certificate common
name). A test regenerates them and fails on any difference.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Literal

from schemas.topics import Service, Topics

Verb = Literal["serve", "call", "publish", "subscribe", "token", "watch"]
Flow = Literal["ingress", "egress"]
Variant = Literal["tcp", "tls", "mtls"]

#: The Zenoh messages a verb needs, by direction at the router (ingress: from the subject).
VERBS: Final[Mapping[Verb, Mapping[Flow, tuple[str, ...]]]] = {
    "serve": {"ingress": ("declare_queryable", "reply"), "egress": ("query",)},
    "call": {"ingress": ("query",), "egress": ("declare_queryable", "reply")},
    "publish": {"ingress": ("put", "delete"), "egress": ("declare_subscriber",)},
    "subscribe": {"ingress": ("declare_subscriber",), "egress": ("put", "delete")},
    # A service also looks up its own token: the container healthcheck.
    "token": {"ingress": ("liveliness_token", "liveliness_query"), "egress": ("liveliness_token", "reply")},
    "watch": {
        "ingress": ("declare_liveliness_subscriber", "liveliness_query"),
        "egress": ("liveliness_token", "reply"),
    },
}

#: A cell whose keys, wildcarded, stand for every cell's.
_TEMPLATE = Topics("CELLID")


def wildcard(key: str) -> str:
    """A cell's ``key`` with its cell id (the second chunk, ``cell/{cell_id}/...``) replaced by ``*``."""
    chunks = key.split("/")
    return "/".join([chunks[0], "*", *chunks[2:]])


@dataclass(frozen=True)
class Grant:
    """``verb`` on one key expression (every cell's)."""

    verb: Verb
    key: str


def _grants(verb: Verb, *keys: str) -> tuple[Grant, ...]:
    return tuple(Grant(verb, wildcard(k)) for k in keys)


def _service(name: Service, *grants: tuple[Grant, ...]) -> tuple[Grant, ...]:
    """A service's grants: its own liveliness token, then ``grants``."""
    return (*_grants("token", _TEMPLATE.alive(name)), *(g for group in grants for g in group))


_T = _TEMPLATE
#: The cell's clients: they start and watch jobs, read the robot, request path transforms.
_CLIENT: Final = (
    *_grants("call", _T.calibration_job, _T.robot_state, _T.path_transform),
    *_grants("subscribe", _T.calibration_progress, _T.calibration_result),
    *_grants("watch", _T.alive_any),
)
#: Grants by identity (a username, or a certificate's common name).
POLICY: Final[Mapping[str, tuple[Grant, ...]]] = {
    "robot_adapter": _service(
        "robot_adapter", _grants("serve", _T.robot_state, _T.robot_move, _T.robot_sweep)
    ),
    "scanner_adapter": _service(
        "scanner_adapter",
        _grants("serve", _T.scanner_scan),
        _grants("call", _T.robot_state, _T.robot_sweep),
    ),
    "calibration_solver": _service(
        "calibration_solver",
        _grants("serve", _T.calibration_job),
        _grants("publish", _T.calibration_progress, _T.calibration_result),
        _grants("call", _T.robot_state, _T.robot_move, _T.scanner_scan),
        _grants("watch", _T.alive_any),
    ),
    "path_transformer": _service(
        "path_transformer",
        _grants("serve", _T.path_transform),
        _grants("call", _T.robot_state, _T.robot_move, _T.scanner_scan),
    ),
    "gateway": _CLIENT,
    "operator": _CLIENT,
}


def access_control(variant: Variant) -> dict[str, Any]:
    """The ``access_control`` section: one rule per (identity, verb, flow), one subject each.

    Subjects are matched by username (``tcp``, ``tls``) or certificate common name (``mtls``);
    over TLS only TLS links match.
    """
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for identity, grants in POLICY.items():
        ids = []
        for verb in dict.fromkeys(g.verb for g in grants):
            keys = [g.key for g in grants if g.verb == verb]
            for flow, messages in VERBS[verb].items():
                rule_id = f"{identity}/{verb}/{flow}"
                rules.append(
                    {
                        "id": rule_id,
                        "permission": "allow",
                        "flows": [flow],
                        "messages": list(messages),
                        "key_exprs": keys,
                    }
                )
                ids.append(rule_id)
        subject: dict[str, Any] = {"id": identity}
        if variant == "mtls":
            subject["cert_common_names"] = [identity]
        else:
            subject["usernames"] = [identity]
        if variant != "tcp":
            subject["link_protocols"] = ["tls"]
        subjects.append(subject)
        policies.append({"id": identity, "rules": ids, "subjects": [identity]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


#: Where the router container finds its secrets (compose mounts them there).
SECRETS: Final = "/run/secrets"
PORT: Final = 7447


def router_config(variant: Variant) -> dict[str, Any]:
    """The whole router configuration of ``variant``: listen, transport security, access control."""
    tls = variant != "tcp"
    transport: dict[str, Any] = {}
    if tls:
        transport["link"] = {
            "protocols": ["tls"],
            "tls": {
                "listen_certificate": f"{SECRETS}/router.crt",
                "listen_private_key": f"{SECRETS}/router.key",
                **(
                    {"enable_mtls": True, "root_ca_certificate": f"{SECRETS}/ca.crt"}
                    if variant == "mtls"
                    else {}
                ),
            },
        }
    if variant != "mtls":
        transport["auth"] = {"usrpwd": {"dictionary_file": f"{SECRETS}/zenoh-users.txt"}}
    return {
        "mode": "router",
        "listen": {"endpoints": [f"{'tls' if tls else 'tcp'}/0.0.0.0:{PORT}"]},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "adminspace": {"enabled": False},
        "transport": transport,
        "access_control": access_control(variant),
    }


def loopback_router_config(port: int, users_file: Path) -> dict[str, Any]:
    """The ``tcp`` router configuration on ``127.0.0.1:port`` with the dictionary ``users_file``:
    the local secure cell (``grindcell cell up``) runs the deployment's access control as is."""
    config = router_config("tcp")
    config["listen"] = {"endpoints": [f"tcp/127.0.0.1:{port}"]}
    config["transport"]["auth"]["usrpwd"]["dictionary_file"] = str(users_file)
    return config


_HEADERS: Final[Mapping[Variant, str]] = {
    "tcp": "TCP; clients authenticate with username/password (transport/auth/usrpwd).",
    "tls": "TLS (server certificate); clients authenticate with username/password.",
    "mtls": "mutual TLS; a client's identity is its certificate's common name.",
}
FILES: Final[Mapping[Variant, str]] = {
    "tcp": "zenoh-router.json5",
    "tls": "zenoh-router.tls.json5",
    "mtls": "zenoh-router.mtls.json5",
}


def render(variant: Variant) -> str:
    """The text of ``variant``'s file (JSON is valid JSON5)."""
    head = (
        f"// grindcell Zenoh router: {_HEADERS[variant]}\n"
        "// Generated by `python -m services.bus.acl deploy/` from services/bus/acl.py; do not edit.\n"
        "// Access control: deny by default; each identity only its own key expressions (cell/*/...).\n"
    )
    return head + json.dumps(router_config(variant), indent=2) + "\n"


def main(argv: list[str] | None = None) -> None:
    """Write the router configurations into a folder (``deploy/``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    folder = parser.parse_args(argv).folder
    for variant, name in FILES.items():
        (folder / name).write_text(render(variant), encoding="utf-8")
        print(folder / name)


if __name__ == "__main__":
    main()
