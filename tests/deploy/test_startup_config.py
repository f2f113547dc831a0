"""Start-up configuration: errors name the variable and exit 2, secrets are never shown, secret
files are read, client mode against a router needs its endpoint, TLS and credentials reach Zenoh."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import SecretStr

from services.bus import BusSettings, zenoh_config
from services.config import EXIT_CONFIG, SETTINGS, check, effective, load, startup
from services.healthcheck import service_of_command
from services.robot_adapter.settings import RobotAdapterSettings


def test_an_invalid_value_fails_start_up_naming_its_variable(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("GRINDCELL_ROBOT_SPEED", "-1")
    monkeypatch.setenv("GRINDCELL_LOG_LEVEL", "loud")
    with pytest.raises(SystemExit) as stop:
        startup(RobotAdapterSettings, "robot_adapter", [])
    assert stop.value.code == EXIT_CONFIG
    err = capsys.readouterr().err
    assert "GRINDCELL_ROBOT_SPEED: Input should be greater than 0" in err
    assert "GRINDCELL_LOG_LEVEL" in err


def test_client_mode_without_the_router_endpoint_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GRINDCELL_MODE", "client")
    with pytest.raises(Exception, match="GRINDCELL_CONNECT: client mode needs") as caught:
        load(BusSettings)
    assert caught.typename == "ConfigError"


def test_a_missing_certificate_file_is_named(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("GRINDCELL_TLS_ROOT_CA", str(tmp_path / "absent.crt"))
    with pytest.raises(Exception, match="GRINDCELL_TLS_ROOT_CA: Path does not point to a file"):
        load(BusSettings)


def test_check_config_prints_settings_without_secrets(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("GRINDCELL_USERNAME", "gateway")
    monkeypatch.setenv("GRINDCELL_PASSWORD", "hunter2")
    monkeypatch.setenv("GRINDCELL_GATEWAY_BOOTSTRAP_KEY", "sk-live-123")
    monkeypatch.setenv("GRINDCELL_GATEWAY_DATABASE_URL", "postgresql+psycopg://cell:pgsecret@db/grindcell")
    assert check("gateway") == 0
    out = capsys.readouterr().out
    shown = json.loads(out)["settings"]
    assert shown["GRINDCELL_USERNAME"] == "gateway"
    assert shown["GRINDCELL_GATEWAY_DATABASE_URL"] == "postgresql+psycopg://cell:********@db/grindcell"
    for secret in ("hunter2", "sk-live-123", "pgsecret"):
        assert secret not in out


def test_every_service_checks_its_configuration(capsys: pytest.CaptureFixture[str]) -> None:
    for service in SETTINGS:
        assert check(service) == 0, service
        assert json.loads(capsys.readouterr().out)["service"] == service


def test_secret_files_are_read_and_the_environment_wins(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    (tmp_path / "grindcell_password").write_text("from-a-file\n", encoding="utf-8")
    (tmp_path / "grindcell_username").write_text("file-user", encoding="utf-8")
    monkeypatch.setenv("GRINDCELL_SECRETS_DIR", str(tmp_path))
    monkeypatch.setenv("GRINDCELL_USERNAME", "env-user")
    settings = load(BusSettings)
    assert settings.password is not None and settings.password.get_secret_value() == "from-a-file"
    assert settings.username == "env-user"
    assert effective(settings)["GRINDCELL_PASSWORD"] == "********"


def test_credentials_and_mutual_tls_reach_the_zenoh_config(tmp_path: Path) -> None:
    for name in ("ca.crt", "me.crt", "me.key"):
        (tmp_path / name).write_text("-", encoding="utf-8")
    settings = BusSettings(
        mode="client",
        connect=("tls/router:7447",),
        username="calibration_solver",
        password=SecretStr("pw"),
        tls_root_ca=tmp_path / "ca.crt",
        tls_certificate=tmp_path / "me.crt",
        tls_private_key=tmp_path / "me.key",
    )
    conf = json.loads(str(zenoh_config(settings)))
    tls = conf["transport"]["link"]["tls"]
    assert conf["transport"]["auth"]["usrpwd"]["user"] == "calibration_solver"
    assert tls["root_ca_certificate"] == str(tmp_path / "ca.crt")
    assert tls["enable_mtls"] is True and tls["connect_private_key"] == str(tmp_path / "me.key")


def test_a_tls_endpoint_needs_the_ca() -> None:
    with pytest.raises(ValueError, match="tls_root_ca"):
        BusSettings(mode="client", connect=("tls/router:7447",))


def test_the_healthcheck_reads_the_service_from_the_command_line() -> None:
    assert service_of_command(b"/usr/bin/tini\0--\0grindcell-path_transformer\0") == "path_transformer"
    assert service_of_command(b"python\0-m\0services.gateway\0") == "gateway"
    with pytest.raises(ValueError, match="no grindcell service"):
        service_of_command(b"/bin/sh\0")
