"""Gateway apps under ``with TestClient(app)`` (lifespan runs) on a temporary data directory."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fake_bus import FakeBus
from gateway_helpers import Gateway, open_gateway


@pytest.fixture
def gateway(tmp_path: Path) -> Iterator[Gateway]:
    yield from open_gateway(tmp_path, FakeBus(tmp_path / "runs"))
