"""libcal is pure: it imports nothing from the bus, the web, the contracts or the services."""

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
