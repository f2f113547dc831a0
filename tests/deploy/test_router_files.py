"""The router configurations in deploy/ are what services/bus/acl.py generates, the policy
covers every service with key expressions of schemas/topics.py only, and deploy/router_cells.py
makes the same grants per cell, each on its own cell's keys."""

from __future__ import annotations

from pathlib import Path

import pytest
import zenoh
from deploy_scripts import router_cells

from schemas.topics import SERVICES, Topics
from services.bus.acl import FILES, POLICY, VERBS, Variant, access_control, render, wildcard

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
ANY = Topics("c0")


@pytest.mark.parametrize("variant", list(FILES))
def test_committed_router_configs_are_generated(variant: Variant) -> None:
    committed = (DEPLOY / FILES[variant]).read_text(encoding="utf-8")
    assert committed == render(variant), "run `python -m services.bus.acl deploy/` and commit"


@pytest.mark.parametrize("variant", list(FILES))
def test_zenoh_accepts_each_router_config(variant: Variant) -> None:
    conf = zenoh.Config.from_file(str(DEPLOY / FILES[variant]))
    assert '"default_permission":"deny"' in str(conf).replace(" ", "")


def test_every_service_has_an_identity_with_its_own_token() -> None:
    for service in SERVICES:
        tokens = [g.key for g in POLICY[service] if g.verb == "token"]
        assert tokens == [wildcard(ANY.alive(service))]


def _holders(verb: str, key: str) -> set[str]:
    return {who for who, grants in POLICY.items() for g in grants if g.verb == verb and g.key == key}


def test_only_the_solver_and_the_path_transformer_may_command_the_robot() -> None:
    move = wildcard(ANY.robot_move)
    callers, servers = _holders("call", move), _holders("serve", move)
    assert callers == {"calibration_solver", "path_transformer"}
    assert servers == {"robot_adapter"}


def test_identities_are_matched_by_username_or_certificate_name() -> None:
    assert all("usernames" in s for s in access_control("tls")["subjects"])
    assert all(s["link_protocols"] == ["tls"] for s in access_control("tls")["subjects"])
    assert all("cert_common_names" in s for s in access_control("mtls")["subjects"])


def test_rules_only_name_messages_of_their_verb() -> None:
    allowed = {m for flows in VERBS.values() for ms in flows.values() for m in ms}
    rules = access_control("tcp")["rules"]
    assert rules and all(set(r["messages"]) <= allowed and r["permission"] == "allow" for r in rules)


@pytest.mark.parametrize("variant", list(FILES))
def test_the_several_cells_config_confines_each_identity_to_its_cell(variant: Variant) -> None:
    cells = ("line3", "line4")
    text = router_cells.render(variant, cells)
    conf = zenoh.Config.from_json5(text.split("\n", 3)[3])
    assert '"default_permission":"deny"' in str(conf).replace(" ", "")
    section = router_cells.router_config(variant, cells)["access_control"]
    role_wide = access_control(variant)
    assert len(section["rules"]) == len(cells) * len(role_wide["rules"])
    rules = {r["id"]: r for r in section["rules"]}
    for policy in section["policies"]:
        cell, role = policy["id"].split(".", 1)
        assert cell in cells and role in POLICY and policy["subjects"] == [policy["id"]]
        keys = {k for r in policy["rules"] for k in rules[r]["key_exprs"]}
        assert keys == {f"cell/{cell}/{g.key.removeprefix('cell/*/')}" for g in POLICY[role]}
    names = [s.get("usernames", s.get("cert_common_names")) for s in section["subjects"]]
    assert names == [[i] for i in router_cells.identities(cells)]


def test_the_several_cells_config_refuses_bad_cell_ids() -> None:
    with pytest.raises(ValueError, match="cell_id"):
        router_cells.router_config("tcp", ["line/3"])
    with pytest.raises(ValueError, match="distinct"):
        router_cells.router_config("tcp", ["line3", "line3"])
