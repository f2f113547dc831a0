"""A 1M-point cloud crosses the bus between processes bit-identical (replay scanner)."""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np
from tests_integration_support import free_base_port

from schemas.scan import ScanReply, ScanRequest
from schemas.topics import Topics
from services.bus import BusSettings, bus_session, request
from services.cell.launcher import Launcher, endpoints


def test_a_million_points_cross_bit_identical(tmp_path: Path) -> None:
    cloud = np.random.default_rng(7).normal(0.0, 100.0, (1_000_000, 3)).astype(np.float32)
    np.save(tmp_path / "a.npy", cloud)
    base = free_base_port()
    launcher = Launcher(
        "bulk",
        base,
        services=("scanner_adapter",),
        max_restarts=0,
        extra_env={"GRINDCELL_SCANNER_MODE": "replay", "GRINDCELL_SCANNER_REPLAY_DIR": str(tmp_path)},
        secure=False,  # the bulk figure is the peers' own link
    )
    launcher.start()
    try:
        with bus_session(
            BusSettings(cell_id="bulk", connect=tuple(endpoints(base, ("scanner_adapter",))))
        ) as s:
            deadline = time.monotonic() + 15
            while True:
                try:
                    reply = request(
                        s, Topics("bulk").scanner_scan, ScanRequest(request_id="b"), (ScanReply,), 10.0
                    )
                    break
                except Exception:
                    assert time.monotonic() < deadline
                    time.sleep(0.2)
        points = reply.arrays["points"]
        assert reply.message.source == "replay:a.npy"
        assert hashlib.sha256(points).hexdigest() == hashlib.sha256(cloud).hexdigest()
    finally:
        assert launcher.stop() == {"scanner_adapter": 0}
