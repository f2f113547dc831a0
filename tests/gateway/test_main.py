"""The gateway's process entry point: ``--check-config`` like every service (exit 0 with the
settings, secrets masked; exit 2 naming a bad variable), and uvicorn started with its loggers
going through the JSON handler."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from services.cell.gateway_process import GatewayProcess
from services.cell.ports import free_port
from services.config import EXIT_CONFIG
from services.gateway import main as gateway_main
from services.logs import JsonFormatter

ROOT = Path(__file__).resolve().parents[2]


def test_check_config_prints_the_gateways_settings_without_secrets(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("GRINDCELL_GATEWAY_PORT", "9090")
    monkeypatch.setenv("GRINDCELL_GATEWAY_BOOTSTRAP_KEY", "gck_secret-admin-key")
    with pytest.raises(SystemExit) as stop:
        gateway_main.main(["--check-config"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    shown = json.loads(out)
    assert shown["service"] == "gateway"
    assert shown["settings"]["GRINDCELL_GATEWAY_PORT"] == 9090
    assert "gck_secret-admin-key" not in out


def test_an_invalid_value_stops_the_gateway_naming_its_variable(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("GRINDCELL_GATEWAY_PORT", "0")
    for argv in (["--check-config"], []):
        with pytest.raises(SystemExit) as stop:
            gateway_main.main(argv)
        assert stop.value.code == EXIT_CONFIG
        err = capsys.readouterr().err
        assert "gateway: configuration error: GRINDCELL_GATEWAY_PORT: Input should be greater than 0" in err


def test_main_serves_the_app_with_uvicorns_loggers_on_the_json_handler(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    served: dict[str, Any] = {}
    monkeypatch.setattr(gateway_main.uvicorn, "run", lambda app, **kw: served.update(app=app, **kw))
    monkeypatch.setenv("GRINDCELL_GATEWAY_HOST", "0.0.0.0")
    monkeypatch.setenv("GRINDCELL_GATEWAY_ALLOW_PLAIN_HTTP", "true")  # off loopback: TLS or this flag
    monkeypatch.setenv("GRINDCELL_GATEWAY_PORT", "8181")
    monkeypatch.setenv("GRINDCELL_GATEWAY_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("GRINDCELL_LOG_FORMAT", "json")
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    try:
        gateway_main.main([])
        assert isinstance(root.handlers[0].formatter, JsonFormatter)
    finally:
        root.handlers[:], root.level = saved[0], saved[1]
    assert (served["host"], served["port"]) == ("0.0.0.0", 8181)
    assert served["log_config"] is None, "uvicorn's own logging config would bypass the JSON handler"
    assert served["app"].state.settings.gateway_data_dir == tmp_path


#: The gateway's two command lines: the module, and ``grindcell gateway`` (which becomes it).
COMMANDS = (("-m", "services.gateway"), ("-m", "services.cli", "gateway"))


@pytest.mark.parametrize("command", COMMANDS, ids=["module", "grindcell"])
def test_python_m_services_gateway_takes_the_flag(tmp_path: Path, command: tuple[str, ...]) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("GRINDCELL_")}
    env |= {"GRINDCELL_SECRETS_DIR": str(tmp_path), "GRINDCELL_GATEWAY_DATA_DIR": str(tmp_path)}
    ok = subprocess.run(
        [sys.executable, *command, "--check-config"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["service"] == "gateway"
    bad = subprocess.run(
        [sys.executable, *command, "--check-config"],
        cwd=ROOT,
        env=env | {"GRINDCELL_GATEWAY_KFOLD": "many"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == EXIT_CONFIG
    assert "GRINDCELL_GATEWAY_KFOLD" in bad.stderr


def test_grindcell_gateway_serves_until_sigterm(tmp_path: Path) -> None:
    """``grindcell gateway`` (no flag) serves: it once exited 2, argparse reading the CLI's argv."""
    env = {"GRINDCELL_SECRETS_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    gateway = GatewayProcess("cli", free_port(), tmp_path / "data", [], "k" * 32, env, command=COMMANDS[1])
    try:
        gateway.start()
        assert gateway.answers()
    finally:
        code = gateway.stop()
    # A graceful stop; uvicorn re-raises the SIGTERM after its shutdown (newer releases), so -15.
    assert code in (0, -signal.SIGTERM)
