"""The emulators are separate programs: nothing in ``services`` (the driver above all) imports them;
they reach the driver over the wire only."""

from __future__ import annotations

import ast
from pathlib import Path

import services

ROOT = Path(services.__file__).parent


def _imports(source: Path) -> list[tuple[int, str]]:
    tree = ast.parse(source.read_text(encoding="utf-8"), filename=str(source))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
    return found


def test_no_service_imports_an_emulator() -> None:
    sources = sorted(ROOT.rglob("*.py"))
    assert any(s.parent.name == "abb" for s in sources)  # the driver package is among them
    offences = [
        f"{src.relative_to(ROOT.parent)}:{line}: imports {module}"
        for src in sources
        for line, module in _imports(src)
        if module.split(".")[0] == "emulators"
    ]
    assert offences == []


def test_the_check_sees_an_emulator_import(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("import emulators.abb_rws\nfrom emulators.abb_rws import server\nimport servicesx\n")
    assert [m for _, m in _imports(probe)] == ["emulators.abb_rws", "emulators.abb_rws", "servicesx"]
