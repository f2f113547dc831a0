"""Two Zenoh peers in this process on a free loopback port, multicast scouting off."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import zenoh

from services.bus import BusSettings, bus_session
from services.cell.ports import free_port


@pytest.fixture
def peers() -> Iterator[tuple[zenoh.Session, zenoh.Session, BusSettings]]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    server = BusSettings(cell_id="t1", listen=(endpoint,), lease_ms=1000)
    client = BusSettings(cell_id="t1", connect=(endpoint,), lease_ms=1000)
    with bus_session(server) as a, bus_session(client) as b:
        time.sleep(0.3)
        yield a, b, server
