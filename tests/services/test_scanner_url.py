"""``grindcell cell up --scanner URL``: the URL becomes the scanner adapter's settings, or the
command refuses it in one line (exit 2) before anything starts."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from services.cell.scanner_url import scanner_env
from services.cli._cell import cell_app
from services.scanner_adapter.settings import ScannerAdapterSettings


def _settings(env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> ScannerAdapterSettings:
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    return ScannerAdapterSettings()


def test_export_folder_url(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    s = _settings(scanner_env(f"export-folder://{tmp_path}?timeout_s=1.5"), monkeypatch)
    assert (s.scanner_mode, s.scanner_export_dir, s.scanner_export_timeout_s) == (
        "export-folder",
        tmp_path,
        1.5,
    )


def test_profiles_url(monkeypatch: pytest.MonkeyPatch) -> None:
    env = scanner_env("profiles://0.0.0.0:6511?latency_ms=12.5&sweep_s=3&max_delay_ms=40")
    monkeypatch.setenv("GRINDCELL_SCANNER_PROFILER_SWING", "[[0,0,0,0,0,0],[0.1,0,0,0,0,0],2.0,0.0]")
    s = _settings(env, monkeypatch)
    assert (s.scanner_mode, s.scanner_egm_host, s.scanner_egm_port) == ("profiles", "0.0.0.0", 6511)
    assert s.scanner_latency_s == pytest.approx(0.0125) and s.scanner_sweep_s == 3.0
    assert s.scanner_egm_max_delay_s == pytest.approx(0.04)


def test_profiles_without_a_swing_has_the_robot_sweep(monkeypatch: pytest.MonkeyPatch) -> None:
    s = _settings(scanner_env("profiles://127.0.0.1:6510"), monkeypatch)
    assert s.scanner_profiler_swing is None and s.scanner_sweep_reach_mm == 40.0


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("ftp://x", "unknown scheme 'ftp'"),
        ("profiles://127.0.0.1", r"expected profiles://HOST:PORT"),
        ("profiles://h:99999", "Port out of range"),
        ("export-folder://relative", r"expected export-folder:///ABSOLUTE/FOLDER"),
        ("export-folder:///x?timeout=2", r"unknown parameter 'timeout' \(known: timeout_s\)"),
        ("export-folder:///x?timeout_s=soon", "timeout_s: expected a number, got 'soon'"),
        ("profiles://h:1?sweep_s=-1", "sweep_s: expected a positive number, got -1"),
    ],
)
def test_bad_urls_are_named(url: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        scanner_env(url)


def test_cell_up_refuses_a_bad_scanner_url_before_starting_anything() -> None:
    result = CliRunner().invoke(cell_app, ["up", "--scanner", "ftp://x"])
    assert result.exit_code == 2
    assert "error: --scanner ftp://x: unknown scheme 'ftp'" in result.output
