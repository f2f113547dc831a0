"""Layering: libcal is pure (nothing from the bus, the web, the contracts or the services), and
production code does not import the simulation."""

from __future__ import annotations

import ast
from pathlib import Path

import libcal

FORBIDDEN = ("zenoh", "fastapi", "pydantic", "pydantic_settings", "schemas", "services")


def _imported_modules(source: Path) -> list[tuple[int, str]]:
    """(line, top-level module) of every import statement in ``source``."""
    tree = ast.parse(source.read_text(encoding="utf-8"), filename=str(source))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module.split(".")[0]))
    return found


def test_libcal_imports_no_outer_layer() -> None:
    root = Path(libcal.__file__).parent
    sources = sorted(root.rglob("*.py"))
    assert len(sources) > 10
    offences = [
        f"{src.relative_to(root.parent)}:{line}: imports {module}"
        for src in sources
        for line, module in _imported_modules(src)
        if module in FORBIDDEN
    ]
    assert offences == []


def test_scanner_sees_imports(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("import zenoh.ext\nfrom pydantic import BaseModel\nfrom . import x\n")
    assert [m for _, m in _imported_modules(probe)] == ["zenoh", "pydantic"]


#: Production code: what runs at a real cell. It may not import the simulation (truth, noise,
#: synthetic sensors); the candidate poses and the blade's scan views it needs live in
#: ``libcal.planning`` and ``libcal.path``.
PRODUCTION = (
    "libcal",
    "services/path_transformer",
    "services/calibration_solver",
    "services/gateway",
    "services/workflows",
    "services/robot_adapter/driver.py",
    "services/io",
    "services/store",
    "services/bus",
)

#: The simulation itself, and its own workflows, allowed to import it: ``grindcell simulate`` and
#: its scans, the simulated blade scans, and the set-up's simulated truth (``true_robot``, Table II).
SIMULATION_WORKFLOWS = (
    *(
        str(p.relative_to(Path(libcal.__file__).parent.parent))
        for p in (Path(libcal.__file__).parent / "simulation").rglob("*.py")
    ),
    "services/workflows/simulate.py",
    "services/workflows/scan_simulation.py",
    "services/workflows/blade_simulation.py",
    "services/workflows/setups.py",
)


def _imports_simulation(source: Path) -> list[int]:
    """Lines of ``source`` that import ``libcal.simulation`` (or a module of it)."""
    tree = ast.parse(source.read_text(encoding="utf-8"), filename=str(source))
    lines = []
    for node in ast.walk(tree):
        names = (
            [a.name for a in node.names]
            if isinstance(node, ast.Import)
            else [node.module or ""]
            if isinstance(node, ast.ImportFrom) and node.level == 0
            else []
        )
        if any(n == "libcal.simulation" or n.startswith("libcal.simulation.") for n in names):
            lines.append(node.lineno)
        if isinstance(node, ast.ImportFrom) and node.module == "libcal":
            lines += [node.lineno for a in node.names if a.name == "simulation"]
    return lines


def test_production_code_imports_no_simulation() -> None:
    root = Path(libcal.__file__).parent.parent
    sources = [
        src
        for entry in PRODUCTION
        for src in ([root / entry] if entry.endswith(".py") else sorted((root / entry).rglob("*.py")))
        if str(src.relative_to(root)) not in SIMULATION_WORKFLOWS
    ]
    assert len(sources) > 30
    offences = [
        f"{src.relative_to(root)}:{line}: imports libcal.simulation"
        for src in sources
        for line in _imports_simulation(src)
    ]
    assert offences == []


def test_simulation_probe_sees_imports(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text(
        "import libcal.simulation\nfrom libcal.simulation._cells import X\nfrom libcal import simulation\n"
        "from libcal.planning import physical_poses\n"
    )
    assert _imports_simulation(probe) == [1, 2, 3]
