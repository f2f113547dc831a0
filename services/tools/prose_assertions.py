"""Count the test assertions that match the text a CLI run printed (issue 15: tests tied to wording).

A CLI run's text is a name unpacked from ``run_cli(...)`` or from a module helper returning
``tuple[int, str, str]`` (code, stdout, stderr), the ``.stdout`` / ``.stderr`` / ``.output`` of a
result, or a part of ``capsys.readouterr()``. An ``assert`` counts when it applies a string test
to such text (``"…" in text``, ``text == "…"``, ``text.startswith``, ``text.splitlines()``,
``re.search(…, text)``, ``text.count``) — not when the text is parsed first (``json.loads``).

Usage: ``python -m services.tools.prose_assertions tests [--stdout | --stderr] [--list]``
(``--stdout``: only the standard output's text; ``--list``: each assertion with its line).
The count is a heuristic: it includes assertions that are not about a report's wording (a
secret absent from the output, an empty stdout, the version string); the report of issue 15
lists which remain and why.
"""

from __future__ import annotations

import ast
import sys
from collections import Counter
from pathlib import Path

#: The streams: index in ``(stdout, stderr)`` and the attribute names that hold them.
STREAMS = {"--stdout": (0, {"stdout", "output", "out"}), "--stderr": (1, {"stderr", "err"})}
ALL_ATTRS = {"stdout", "stderr", "output", "out", "err"}
TEXT_METHODS = {"startswith", "endswith", "count", "splitlines", "find"}
REGEX_FUNCTIONS = {"search", "match", "findall", "fullmatch"}
TRANSFORMS = {"strip", "rstrip", "lower", "splitlines"}


def cli_helpers(tree: ast.Module) -> set[str]:
    """Functions of the module returning ``tuple[int, str, str]``: a CLI run's (code, stdout, stderr)."""
    return {
        f.name
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef)
        and f.returns is not None
        and ast.unparse(f.returns) == "tuple[int, str, str]"
    }


def _called(node: ast.Call) -> str:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""


def text_names(fn: ast.AST, helpers: set[str], stream: int | None, attrs: set[str]) -> set[str]:
    """Local names bound to a CLI run's text in ``fn`` (of ``stream`` only, if given)."""
    names: set[str] = set()
    for node in ast.walk(fn):
        if not isinstance(node, ast.Assign):
            continue
        value = node.value
        for target in node.targets:
            if isinstance(value, ast.Call) and isinstance(target, ast.Tuple):
                called = _called(value)
                if called in helpers | {"run_cli", "readouterr"}:
                    parts = target.elts[0 if called == "readouterr" else 1 :]
                    for i, e in enumerate(parts):
                        if isinstance(e, ast.Name) and e.id != "_" and stream in (None, i):
                            names.add(e.id)
            if isinstance(value, ast.Attribute) and value.attr in attrs and isinstance(target, ast.Name):
                names.add(target.id)
    return names


def _is_text(node: ast.AST, names: set[str], attrs: set[str]) -> bool:
    if isinstance(node, ast.Name):
        return node.id in names
    if isinstance(node, ast.Attribute) and node.attr in attrs:
        return True
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr in TRANSFORMS:
        return _is_text(node.func.value, names, attrs)
    if isinstance(node, ast.Subscript):
        return _is_text(node.value, names, attrs)
    return False


def matches_prose(test: ast.AST, names: set[str], attrs: set[str]) -> bool:
    """Whether the assertion ``test`` applies a string test to a CLI run's text."""
    for sub in ast.walk(test):
        if isinstance(sub, ast.Compare) and any(
            _is_text(p, names, attrs) for p in (sub.left, *sub.comparators)
        ):
            return True
        if isinstance(sub, ast.Call) and isinstance(sub.func, ast.Attribute):
            if sub.func.attr in TEXT_METHODS and _is_text(sub.func.value, names, attrs):
                return True
            if sub.func.attr in REGEX_FUNCTIONS and any(_is_text(a, names, attrs) for a in sub.args):
                return True
    return False


def count(root: Path, stream: int | None, attrs: set[str], listing: bool) -> Counter[str]:
    """Per test file, the assertions matching a CLI run's text (printed one a line if ``listing``)."""
    per_file: Counter[str] = Counter()
    for path in sorted(root.rglob("test_*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        helpers = cli_helpers(tree)
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            names = text_names(fn, helpers, stream, attrs)
            for node in ast.walk(fn):
                if isinstance(node, ast.Assert) and matches_prose(node.test, names, attrs):
                    per_file[str(path)] += 1
                    if listing:
                        print(f"{path}:{node.lineno}: {ast.unparse(node.test)[:160]}")
    return per_file


def main(argv: list[str]) -> None:
    """Print the count per file and the total."""
    roots = [Path(a) for a in argv if not a.startswith("--")] or [Path("tests")]
    chosen = next((STREAMS[a] for a in argv if a in STREAMS), None)
    stream, attrs = (None, ALL_ATTRS) if chosen is None else chosen
    total: Counter[str] = Counter()
    for root in roots:
        total += count(root, stream, attrs, "--list" in argv)
    for name, n in sorted(total.items()):
        print(f"{n:4d} {name}")
    print(f"{sum(total.values()):4d} total")


if __name__ == "__main__":
    main(sys.argv[1:])
