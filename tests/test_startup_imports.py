"""What each entry point loads before it does anything: a fresh interpreter per module, the heavy
packages it must not pull in named on failure (issue 16: `grindcell --version` took 5 s)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from services.cli.entry import COMMANDS, app

#: Web, database, 3-D and plotting stacks: seconds of import between them.
WEB_DB = ("fastapi", "starlette", "uvicorn", "sqlalchemy", "alembic", "httpx", "jinja2")
PLOTS_3D = ("open3d", "small_gicp", "matplotlib", "plotly", "dash")
#: The blade and registration code (services.cli._blade was 1.4 s of `grindcell --version`).
BLADE = (
    "services.cli._blade",
    "services.cli._blade_register",
    "services.cli._blade_path",
    "services.workflows.blade",
    "services.io.blade_files",
    "libcal.registration",
    "libcal.path",
)
GATEWAY = ("services.gateway",)
BUS = ("zenoh", "services.bus")

#: module → what importing it must not load.
FORBIDDEN: dict[str, tuple[str, ...]] = {
    # --version and --help: typer and the command table, nothing numerical.
    "services.cli.entry": (
        *WEB_DB,
        *PLOTS_3D,
        *BLADE,
        *GATEWAY,
        *BUS,
        "numpy",
        "scipy",
        "pydantic",
        "schemas",
        "libcal",
    ),
    # simulate / calibrate / evaluate: numpy, pydantic, the calibration code; no scipy at import.
    "services.cli.main": (*WEB_DB, *PLOTS_3D, *BLADE, *GATEWAY, *BUS, "scipy"),
    "services.robot_adapter.main": (*WEB_DB, *PLOTS_3D, *BLADE, *GATEWAY),
    "services.scanner_adapter.main": (*WEB_DB, *PLOTS_3D, *BLADE, *GATEWAY),
    "services.calibration_solver.main": (*WEB_DB, *PLOTS_3D, *BLADE, *GATEWAY),
    "services.path_transformer.main": (*WEB_DB, "matplotlib", "plotly", "dash", *GATEWAY),
    # The gateway serves REST; reports, plots, registration and blade files load on first use.
    "services.gateway.main": ("open3d", "small_gicp", "matplotlib", "plotly", "dash", *BLADE),
}


def _loaded(module: str, names: tuple[str, ...]) -> list[str]:
    """The ``names`` (packages or modules) present in ``sys.modules`` after ``import module`` in a
    fresh interpreter."""
    code = textwrap.dedent(
        f"""
        import json, sys
        import {module}
        names = {list(names)!r}
        print(json.dumps([n for n in names if any(m == n or m.startswith(n + ".") for m in sys.modules)]))
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    return list(json.loads(proc.stdout.splitlines()[-1]))


@pytest.mark.parametrize("module", sorted(FORBIDDEN))
def test_entry_point_does_not_load_heavy_modules(module: str) -> None:
    loaded = _loaded(module, FORBIDDEN[module])
    assert not loaded, f"import {module} loads {', '.join(loaded)}: import them where they are used"


def _first_paragraph(text: str | None) -> str:
    return " ".join((text or "").split("\n\n")[0].split())


@pytest.mark.parametrize("name", list(COMMANDS))
def test_help_line_is_the_commands_own(name: str) -> None:
    command = COMMANDS[name].load(name)
    assert command.name == name
    assert _first_paragraph(COMMANDS[name].help) == _first_paragraph(command.help), (
        f"services/cli/entry.py: the help line of {name!r} differs from its docstring"
    )


def test_root_lists_every_command_without_importing_it() -> None:
    code = textwrap.dedent(
        """
        import sys
        from typer.testing import CliRunner
        from services.cli.entry import app
        result = CliRunner().invoke(app, ["--help"], terminal_width=200)
        assert result.exit_code == 0, result.output
        print(result.output)
        commands = [m for m in sys.modules if m.startswith("services.cli._") and m != "services.cli._lazy"]
        print("LOADED", commands)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.rstrip().splitlines()[-1] == "LOADED []"
    for name in COMMANDS:
        assert f" {name} " in proc.stdout, name
    assert app.info.name == "grindcell"
