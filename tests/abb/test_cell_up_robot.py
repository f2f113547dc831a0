"""``grindcell cell up --robot``: a URL that names no ABB controller is refused before anything starts."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from services.cell.scanner_url import scanner_env
from services.cli._cell import _egm_env, _robot_env, cell_app


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("http://10.0.0.1", "the scheme must be abb-rws1:// or abb-rws2://"),
        ("abb-rws1://10.0.0.1:0x50", "the port is not a number"),
    ],
)
def test_bad_robot_url_exits_2_naming_it(url: str, message: str) -> None:
    result = CliRunner().invoke(cell_app, ["up", "--robot", url])
    assert result.exit_code == 2
    assert f"error: --robot: robot URL {url!r}: {message}" in result.output


def test_the_robot_adapter_gets_the_url() -> None:
    assert _robot_env("abb-rws2://10.0.0.1:443") == {"GRINDCELL_ROBOT_URL": "abb-rws2://10.0.0.1:443"}
    assert _robot_env("simulated") == {"GRINDCELL_ROBOT_URL": "simulated"}


def test_the_simulated_robot_streams_egm_to_the_profiles_scanner() -> None:
    env = _robot_env("simulated") | scanner_env("profiles://0.0.0.0:6511")
    assert _egm_env(env) == {"GRINDCELL_ROBOT_EGM_TARGET": "127.0.0.1:6511"}
    real = _robot_env("abb-rws1://10.0.0.1:80") | scanner_env("profiles://10.0.0.2:6511")
    assert _egm_env(real) == {}  # the controller streams its own
    assert _egm_env(_robot_env("simulated") | scanner_env("simulated://")) == {}
