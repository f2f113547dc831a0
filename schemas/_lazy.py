"""Lazy re-exports for a package's ``__init__`` (issue 16: a command imports what it uses).

A package ``__init__`` that re-exports its submodules' names writes them once, as imports under
``if TYPE_CHECKING:`` (what type checkers and readers see), and at run time calls
:func:`lazy_exports`: each name is then imported from its submodule on first access and kept, so
``from services.io import load_dataset`` loads ``services.io._dataset`` and what it needs, not
every file format of the package.

A name that is also a submodule's name (``services.workflows.calibrate``, the function, beside the
module of that name) stays the name exported: importing the submodule does not rebind it, as it
did not when the ``__init__`` imported everything.
"""

from __future__ import annotations

import ast
import importlib
import sys
import types
from pathlib import Path
from typing import Any


def _exports(init_file: str) -> dict[str, str]:
    """Name → module of every ``from <module> import <name>`` under the file's ``if TYPE_CHECKING:``."""
    tree = ast.parse(Path(init_file).read_text(encoding="utf-8"))
    where: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            for stmt in node.body:
                if isinstance(stmt, ast.ImportFrom) and stmt.module and stmt.level == 0:
                    where.update({alias.asname or alias.name: stmt.module for alias in stmt.names})
    return where


class _LazyPackage(types.ModuleType):
    """A package module whose re-exported names are imported on first access."""

    _lazy_exports: dict[str, str]

    def __getattr__(self, name: str) -> Any:
        where = self.__dict__.get("_lazy_exports", {})
        if name not in where:
            raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where[name]), name)
        types.ModuleType.__setattr__(self, name, value)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        submodule = isinstance(value, types.ModuleType) and value.__name__ == f"{self.__name__}.{name}"
        if submodule and name in self.__dict__.get("_lazy_exports", {}):
            return  # the import system binding a submodule over the exported name of the same name
        types.ModuleType.__setattr__(self, name, value)

    def __dir__(self) -> list[str]:
        return sorted({*self.__dict__, *self.__dict__.get("_lazy_exports", {})})


def lazy_exports(package: str, init_file: str) -> None:
    """Make ``package`` (its ``__init__`` at ``init_file``) import its re-exported names on first use.

    The names are those its ``if TYPE_CHECKING:`` block imports; a name not among them raises
    AttributeError as usual.
    """
    module = sys.modules[package]
    types.ModuleType.__setattr__(module, "_lazy_exports", _exports(init_file))
    module.__class__ = _LazyPackage
