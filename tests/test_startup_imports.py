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
#: Simulation, planning, export and the blade documents: what calibrating a dataset does not use
#: (calibrate of 80 poses ≤ 1 s wall, issue 16).
NOT_CALIBRATING = (
    "libcal.simulation",
    "libcal.planning",
    "libcal.export",
    "services.workflows.simulate",
    "services.workflows.compare",
    "services.workflows.export",
    "services.workflows.setups",
    "services.io._measurements_csv",
    "services.io._targets",
    "schemas.blade",
    "schemas.path_transform",
    "schemas.planning",
)
#: Packages whose __init__ re-exports its submodules' names lazily (schemas._lazy).
LAZY_PACKAGES = ("schemas", "services.io", "services.workflows")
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
    # calibrate: the calibration code and the files it reads and writes.
    "services.cli._calibrate": (*WEB_DB, *PLOTS_3D, *BLADE, *GATEWAY, *BUS, "scipy", *NOT_CALIBRATING),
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


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_lazy_package_exports_every_name_it_lists(package: str) -> None:
    code = textwrap.dedent(
        f"""
        import importlib, json
        module = importlib.import_module({package!r})
        missing = [n for n in module.__all__ if not hasattr(module, n)]
        unlisted = sorted(set(module._lazy_exports) - set(module.__all__))
        print(json.dumps([missing, unlisted, set(module.__all__) <= set(dir(module))]))
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    missing, unlisted, in_dir = json.loads(proc.stdout.splitlines()[-1])
    assert missing == [], f"{package}.__all__ names its TYPE_CHECKING imports do not provide: {missing}"
    assert unlisted == [], f"{package}: imported but not in __all__: {unlisted}"
    assert in_dir


def test_lazy_export_is_not_shadowed_by_its_submodule() -> None:
    """services.workflows.calibrate is a function and a module: importing the module first (as
    the calibrate command does) leaves the package's name the function, as the eager __init__ did."""
    code = textwrap.dedent(
        """
        import services.workflows.calibrate
        import services.workflows as workflows
        from services.workflows import calibrate, simulate
        print(callable(calibrate), type(calibrate).__name__, type(simulate).__name__)
        try:
            workflows.no_such_name
        except AttributeError as exc:
            print(exc)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [
        "True function function",
        "module 'services.workflows' has no attribute 'no_such_name'",
    ]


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
