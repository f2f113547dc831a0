"""The image installs ``pyproject.toml``'s dependencies only (no ``dev`` extra): every third-party
module that the shipped packages import must come from a declared dependency, directly or as one
of its own requirements (``grindcell --version`` in the image failed on an undeclared ``httpx``)."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from functools import cache
from importlib.metadata import PackageNotFoundError, packages_distributions, requires
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ("libcal", "schemas", "services")
#: Imported only where a feature is used, and declared elsewhere (an extra).
OPTIONAL = {"psycopg"}


def _name(requirement: str) -> str:
    return re.split(r"[\s\[<>=!~;(]", requirement, maxsplit=1)[0].lower().replace("_", "-")


@cache
def _closure(distribution: str) -> frozenset[str]:
    """``distribution`` and everything it requires unconditionally, by normalised name."""
    seen = {distribution}
    try:
        needed = requires(distribution) or []
    except PackageNotFoundError:
        return frozenset(seen)
    for requirement in needed:
        if "extra ==" not in requirement and 'extra=="' not in requirement:
            seen |= _closure(_name(requirement))
    return frozenset(seen)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


def test_every_imported_third_party_module_is_a_declared_dependency() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    allowed: set[str] = set()
    for requirement in project["dependencies"]:
        allowed |= _closure(_name(requirement))
    providers = packages_distributions()
    missing: dict[str, set[str]] = {}
    for package in SHIPPED:
        for path in (ROOT / package).rglob("*.py"):
            for module in _imports(path) - set(sys.stdlib_module_names) - set(SHIPPED) - OPTIONAL:
                dists = {d.lower().replace("_", "-") for d in providers.get(module, [module])}
                if not dists & allowed:
                    missing.setdefault(module, set()).add(str(path.relative_to(ROOT)))
    assert not missing, f"imported but not in [project] dependencies: {missing}"


def test_the_postgres_extra_is_the_psycopg_3_driver() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extra = project["optional-dependencies"]["postgres"]
    assert [_name(r) for r in extra] == ["psycopg"] and "[binary]" in extra[0]
