"""``python -m services.tools.layers``: the import graph between the packages, and its rules.

Nodes are ``libcal``, ``schemas`` and each subpackage or top-level module of ``services``
(``services.cli``, ``services.gateway``, ``services.config``, …). An edge A → B is any
``import`` in A's files of a module in B, lazy imports inside functions included. The rules
(:data:`FORBIDDEN`): libcal imports no other node, schemas no service, the CLI nothing of the
gateway (it starts it as ``python -m services.gateway``).

Prints one line per node with the nodes it imports, then the broken rules; exits 1 if any.
``--json`` prints ``{"edges": {node: [nodes]}, "violations": [...]}`` instead.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

#: The repository root (the packages' parent).
ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("libcal", "schemas", "services")


@dataclass(frozen=True)
class Rule:
    """No edge from ``source`` to any node starting with one of ``targets``; ``why`` says why."""

    source: str
    targets: tuple[str, ...]
    why: str

    def forbids(self, source: str, target: str) -> bool:
        """Is the edge ``source`` → ``target`` against this rule?"""
        return _within(source, self.source) and any(_within(target, t) for t in self.targets)


FORBIDDEN: tuple[Rule, ...] = (
    Rule("libcal", ("schemas", "services"), "libcal is the pure numerical library"),
    Rule("schemas", ("services",), "the contracts do not depend on what implements them"),
    Rule("services.cli", ("services.gateway",), "the CLI starts the gateway as a process"),
)


def _within(node: str, prefix: str) -> bool:
    return node == prefix or node.startswith(prefix + ".")


def node_of(module: str) -> str | None:
    """The graph node of a dotted module name (None: not one of the packages)."""
    parts = module.split(".")
    if parts[0] not in PACKAGES:
        return None
    if parts[0] != "services" or len(parts) == 1:
        return parts[0]
    return f"services.{parts[1]}"


def _module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def module_imports(path: Path, root: Path = ROOT) -> Iterator[str]:
    """Every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = _module_name(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            yield module
            yield from (f"{module}.{alias.name}" for alias in node.names)


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Node → the other nodes its files import."""
    edges: dict[str, set[str]] = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            source = node_of(_module_name(path, root))
            if source is None:
                continue
            targets = edges.setdefault(source, set())
            for module in module_imports(path, root):
                target = node_of(module)
                if target is not None and target != source:
                    targets.add(target)
    return edges


def violations(edges: dict[str, set[str]]) -> list[str]:
    """``source → target: why`` for every edge a rule forbids."""
    return [
        f"{source} → {target}: {rule.why}"
        for source, targets in sorted(edges.items())
        for target in sorted(targets)
        for rule in FORBIDDEN
        if rule.forbids(source, target)
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """Print the graph (or its JSON) and the broken rules; 1 if there are any."""
    parser = argparse.ArgumentParser(prog="python -m services.tools.layers", description=__doc__)
    parser.add_argument("--json", action="store_true", help="Print the graph as JSON.")
    args = parser.parse_args(argv)
    edges = import_graph()
    broken = violations(edges)
    if args.json:
        graph = {node: sorted(targets) for node, targets in sorted(edges.items())}
        print(json.dumps({"edges": graph, "violations": broken}, indent=2))
    else:
        width = max(map(len, edges))
        for node, targets in sorted(edges.items()):
            print(f"{node:<{width}} → {', '.join(sorted(targets)) or '(nothing)'}")
        for line in broken:
            print(f"forbidden: {line}", file=sys.stderr)
    return 1 if broken else 0


if __name__ == "__main__":
    raise SystemExit(main())
