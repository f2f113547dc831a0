"""deploy/ agrees with the code: every variable a service reads is in .env.example, compose runs
every service with its own identity, every key expression of the router's access control is a
key of schemas/topics.py, the router image is the wheel's Zenoh minor; and one cell of several
on a shared router (compose.cell.yaml, make-secrets.sh CELL_ID) logs in as router_cells.py's
per-cell identities."""

from __future__ import annotations

import os
import re
import shutil
import ssl
import subprocess
from importlib.metadata import version
from pathlib import Path
from typing import Any

import pytest
import yaml
from deploy_scripts import router_cells

from schemas.topics import SERVICES, Topics
from services.bus.acl import FILES, POLICY, Variant, router_config, wildcard
from services.bus.settings import SECRETS_DIR_VARIABLE
from services.config import SETTINGS, env_name, settings_class
from services.store import DATA_DIR_ENV

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
#: Read outside the settings classes: the secrets folder, and the lifecycle store's folder.
EXTRA_VARIABLES = {SECRETS_DIR_VARIABLE, DATA_DIR_ENV}


def _documented() -> set[str]:
    text = (DEPLOY / ".env.example").read_text(encoding="utf-8")
    return set(re.findall(r"^#?(GRINDCELL_[A-Z0-9_]+)=", text, flags=re.MULTILINE))


def _compose() -> dict[str, Any]:
    loaded: dict[str, Any] = yaml.safe_load((DEPLOY / "compose.yaml").read_text(encoding="utf-8"))
    return loaded


def test_every_variable_a_service_reads_is_documented() -> None:
    read = {env_name(cls, f) for cls in map(settings_class, SETTINGS) for f in cls.model_fields}
    missing = (read | EXTRA_VARIABLES) - _documented()
    assert not missing, f"add to deploy/.env.example: {sorted(missing)}"


def test_every_documented_variable_is_read_or_used_by_compose() -> None:
    read = {env_name(cls, f) for cls in map(settings_class, SETTINGS) for f in cls.model_fields}
    compose_text = (DEPLOY / "compose.yaml").read_text(encoding="utf-8")
    used_by_compose = set(re.findall(r"\$\{(GRINDCELL_[A-Z0-9_]+)", compose_text))
    unknown = _documented() - read - EXTRA_VARIABLES - used_by_compose
    assert not unknown, f"documented but read by nothing: {sorted(unknown)}"


def test_compose_runs_every_service_as_its_own_bus_identity() -> None:
    services = _compose()["services"]
    for name in (*SERVICES, "gateway"):
        service = services[name]
        assert service["command"] == [f"grindcell-{name}"]
        assert service["environment"]["GRINDCELL_USERNAME"] == name
        assert name in POLICY
        assert {"source": f"{name}_password", "target": "grindcell_password"} in service["secrets"]
        assert service["depends_on"]["router"] == {"condition": "service_healthy"}
    assert services["gateway"]["depends_on"]["calibration_solver"] == {"condition": "service_healthy"}


def test_compose_mounts_the_generated_router_config() -> None:
    compose = _compose()
    assert compose["configs"]["router_config"]["file"] == f"./{FILES['tcp']}"
    users = router_config("tcp")["transport"]["auth"]["usrpwd"]["dictionary_file"]
    target = compose["services"]["router"]["secrets"][0]["target"]
    assert users == f"/run/secrets/{target}"


def test_make_secrets_makes_a_password_for_every_identity() -> None:
    script = (DEPLOY / "make-secrets.sh").read_text(encoding="utf-8")
    identities = re.search(r"^identities=\(([^)]*)\)", script, flags=re.MULTILINE)
    assert identities is not None and set(identities.group(1).split()) == set(POLICY)


def _topic_keys(cell: Topics) -> set[str]:
    keys = {getattr(cell, name) for name in dir(Topics) if isinstance(getattr(Topics, name), property)}
    return keys | {cell.alive(s) for s in SERVICES}


@pytest.mark.parametrize("variant", list(FILES))
def test_every_acl_key_expression_is_a_key_of_the_topics_module(variant: Variant) -> None:
    known = {wildcard(k) for k in _topic_keys(Topics("any"))}
    used = {k for rule in router_config(variant)["access_control"]["rules"] for k in rule["key_exprs"]}
    assert used and used <= known, f"not in schemas/topics.py: {sorted(used - known)}"
    assert all(k.startswith("cell/*/") for k in used)


def test_the_router_image_is_the_wheels_zenoh_minor() -> None:
    image = _compose()["services"]["router"]["image"]
    tag = image.rsplit(":", 1)[1]
    wheel = version("eclipse-zenoh")
    assert image.split(":")[0].endswith("eclipse/zenoh")
    assert tag.split(".")[:2] == wheel.split(".")[:2], f"router {tag}, wheel {wheel}"


def test_the_image_is_pinned_non_root_exec_form_with_open3ds_libraries() -> None:
    dockerfile = (DEPLOY / "Dockerfile").read_text(encoding="utf-8")
    base = re.search(r"^ARG BASE_IMAGE=(\S+)$", dockerfile, flags=re.MULTILINE)
    assert base is not None and re.search(r":\d+\.\d+-slim$", base.group(1)), "pin the base by version"
    assert re.search(r"^USER grindcell$", dockerfile, flags=re.MULTILINE)
    assert re.search(r'^ENTRYPOINT \[".+"\]$', dockerfile, flags=re.MULTILINE), "exec form"
    assert "HEALTHCHECK" in dockerfile and "services.healthcheck" in dockerfile
    assert all(lib in dockerfile for lib in ("libusb-1.0-0", "libgomp1", "libegl1", "libgl1"))


# -- one cell of several on a shared router: compose.cell.yaml, make-secrets.sh CELL_ID ------------
class _ComposeLoader(yaml.SafeLoader):
    """YAML with Compose's merge tags, kept as ``{"tag": ..., "value": ...}``."""


def _tagged(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
    value = (
        loader.construct_sequence(node)
        if isinstance(node, yaml.SequenceNode)
        else loader.construct_mapping(node, deep=True)
    )
    return {"tag": node.tag, "value": value}


for _tag in ("!reset", "!override"):
    _ComposeLoader.add_constructor(_tag, _tagged)


def test_compose_cell_runs_each_service_as_its_cells_identity() -> None:
    identities = router_cells.identities(["line3"])
    text = (DEPLOY / "compose.cell.yaml").read_text(encoding="utf-8")
    services = yaml.load(text, Loader=_ComposeLoader)["services"]
    assert services["router"]["profiles"], "the shared router runs elsewhere: not started"
    base = _compose()["services"]
    for name in (*SERVICES, "gateway"):
        username = services[name]["environment"]["GRINDCELL_USERNAME"]
        # Compose's ${VAR} or ${VAR:?message}, with the cell id put in
        interpolated = re.sub(r"^\$\{GRINDCELL_CELL_ID(:\?[^}]*)?\}", "line3", username)
        assert interpolated == f"line3.{name}" and interpolated in identities, username
        assert "router" in base[name]["depends_on"]
        depends = services[name]["depends_on"]
        if name == "gateway":
            solver = {"calibration_solver": base[name]["depends_on"]["calibration_solver"]}
            assert depends == {"tag": "!override", "value": solver}
        else:
            assert depends == {"tag": "!reset", "value": []}


@pytest.mark.skipif(shutil.which("openssl") is None, reason="make-secrets.sh needs openssl")
def test_make_secrets_for_a_cell_makes_its_identities_for_the_shared_router(tmp_path: Path) -> None:
    shutil.copy(DEPLOY / "make-secrets.sh", tmp_path)
    subprocess.run(["bash", str(tmp_path / "make-secrets.sh"), "line3"], check=True, capture_output=True)
    lines = (tmp_path / "secrets" / "zenoh-users.txt").read_text(encoding="utf-8").splitlines()
    users = [line.split(":", 1)[0] for line in lines]
    assert users == router_cells.identities(["line3"])
    for line in lines:
        role = line.split(":", 1)[0].removeprefix("line3.")
        password = (tmp_path / "secrets" / f"{role}.password").read_text(encoding="utf-8").strip()
        assert line == f"line3.{role}:{password}"
    refused = subprocess.run(["bash", str(tmp_path / "make-secrets.sh"), "line/3"], capture_output=True)
    assert refused.returncode == 2


def test_make_secrets_makes_the_gateways_https_certificate_and_compose_mounts_it(tmp_path: Path) -> None:
    shutil.copy(DEPLOY / "make-secrets.sh", tmp_path)
    env = {**os.environ, "GATEWAY_TLS_SAN": "DNS:cell3.plant.example"}
    subprocess.run(["bash", str(tmp_path / "make-secrets.sh")], check=True, capture_output=True, env=env)
    cert, key = tmp_path / "secrets" / "gateway-tls.crt", tmp_path / "secrets" / "gateway-tls.key"
    ssl.create_default_context(ssl.Purpose.CLIENT_AUTH).load_cert_chain(cert, key)  # a matching pair
    text = subprocess.run(
        ["openssl", "x509", "-in", str(cert), "-noout", "-ext", "subjectAltName"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    for name in ("DNS:localhost", "DNS:gateway", "IP Address:127.0.0.1", "DNS:cell3.plant.example"):
        assert name in text
    assert oct(key.stat().st_mode & 0o777) == "0o600"
    before = cert.read_bytes()
    subprocess.run(["bash", str(tmp_path / "make-secrets.sh")], check=True, capture_output=True)
    assert cert.read_bytes() == before, "an existing certificate is kept"
    gateway = yaml.safe_load((DEPLOY / "compose.yaml").read_text(encoding="utf-8"))["services"]["gateway"]
    mounted = {s["target"] for s in gateway["secrets"]}
    env_paths = {gateway["environment"][f"GRINDCELL_GATEWAY_TLS_{k}"] for k in ("CERTIFICATE", "PRIVATE_KEY")}
    assert (
        env_paths
        == {f"/run/secrets/{t}" for t in ("gateway-tls.crt", "gateway-tls.key")}
        <= {f"/run/secrets/{t}" for t in mounted}
    )
