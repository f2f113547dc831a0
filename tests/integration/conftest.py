"""Real service processes on loopback: a fresh port block per test, a client session beside them.

The cell is the default secure one (a router with access control, a password per identity); the
test's session joins as the ``operator``. ``@pytest.mark.parametrize("cell", ["dev"], indirect=True)``
gives the development peer mode instead. See :mod:`cell_processes`.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from cell_processes import Cell, running_cell


@pytest.fixture
def cell(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Cell]:
    with running_cell(tmp_path, secure=getattr(request, "param", "secure") == "secure") as c:
        yield c
