"""Gateway test helpers: a running gateway app on a temporary data directory, with keys of each scope.

A module of its own (not conftest) so that tests import it by a name no other test folder's
conftest shadows.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fake_bus import FakeBus
from fastapi.testclient import TestClient

from services.gateway.app import create_app
from services.gateway.auth import register_key
from services.gateway.settings import GatewaySettings

ADMIN_KEY = "gck_test-admin-key-0123456789abcdef"


@dataclass
class Gateway:
    client: TestClient
    bus: FakeBus
    settings: GatewaySettings
    keys: dict[str, str]

    def headers(self, scope: str = "operate", **extra: str) -> dict[str, str]:
        return {"X-API-Key": self.keys[scope], **extra}

    def wait_job(
        self, job_id: str, until: Callable[[dict[str, Any]], bool], timeout_s: float = 60.0
    ) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            job = self.client.get(f"/v1/calibration-jobs/{job_id}", headers=self.headers("read")).json()
            if until(job):
                return job
            time.sleep(0.05)
        raise AssertionError(f"job {job_id} did not reach the condition: {job}")


def settings_for(tmp: Path, archive: Path | None = None) -> GatewaySettings:
    return GatewaySettings(
        cell_id="cell1",
        solver_archive_dir=archive or tmp / "runs",
        gateway_solver_grace_s=0.5,
        gateway_data_dir=tmp / "gw",
        gateway_bootstrap_key=ADMIN_KEY,
        gateway_dispatch_interval_s=0.05,
        gateway_recovery_wait_s=0.2,
        gateway_max_upload_bytes=200_000,
        gateway_kfold=4,
    )


def open_gateway(tmp: Path, bus: FakeBus, **overrides: Any) -> Iterator[Gateway]:
    """A running gateway on ``tmp`` with ``bus``, and keys of each scope; ``overrides``: settings
    other than :func:`settings_for`'s."""
    settings = settings_for(tmp, bus.archive).model_copy(update=overrides)
    app = create_app(settings, lambda _: bus)
    with TestClient(app) as client:
        keys = {"admin": ADMIN_KEY}
        for scope in ("read", "operate"):
            keys[scope] = register_key(app.state.db, f"test-{scope}", [scope])[1]
        yield Gateway(client, bus, settings, keys)
